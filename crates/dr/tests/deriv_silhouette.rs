//! A silhouette fit that needs the boundary derivatives of Sec 4.4.3: a silhouette is exactly
//! constant inside and outside, so every bit of its gradient lives on occlusion-boundary pixels
//! (½[−1, 0, 1] across the boundary). With them the 3D translation (image shift and scale) is
//! recovered; with their rows zeroed the solver cannot move from the start.

mod deriv_support;

use bodykit_autodiff::solve::{dogleg, DoglegOptions};
use bodykit_autodiff::{Array, ArrayProblem, AutodiffError, Csr, Node};
use bodykit_dr::raster::meshes::uv_sphere;
use bodykit_dr::render::{Appearance, Attributes, Renderer, SceneNode, Wrt};
use bodykit_dr::{Camera, CpuRasterizer};
use glam::DVec3;

/// The silhouette node with the Jacobian rows of boundary pixels set to zero.
struct WithoutBoundary<'a>(SceneNode<'a>);

impl Node for WithoutBoundary<'_> {
    fn input_len(&self) -> usize {
        self.0.input_len()
    }
    fn output_len(&self) -> usize {
        self.0.output_len()
    }
    fn eval(&self, x: &[f64], jacobian: bool) -> Result<(Vec<f64>, Option<Csr>), AutodiffError> {
        let (y, j) = self.0.eval(x, jacobian)?;
        let verts: Vec<DVec3> = x.chunks_exact(3).map(DVec3::from_slice).collect();
        let frame = self
            .0
            .renderer
            .render(&self.0.camera, &verts, Attributes::Silhouette)?;
        let j = j.map(|mut j| {
            for (p, &b) in frame.buffers.boundary.iter().enumerate() {
                if b != 0 {
                    let (s, e) = (j.indptr[p], j.indptr[p + 1]);
                    j.values[s..e].iter_mut().for_each(|v| *v = 0.0);
                }
            }
            j
        });
        Ok((y, j))
    }
}

fn fit(node: &dyn Node, v0: &[DVec3], start: [f64; 3]) -> Vec<f64> {
    let n = v0.len();
    let flat = v0.iter().flat_map(|v| v.to_array()).collect();
    let base = Array::constant(flat, &[n, 3]).unwrap();
    let problem = ArrayProblem::new(
        vec![vec![3]],
        |vars: &[Array]| base.add(&vars[0])?.apply(node),
        &start,
    )
    .unwrap();
    let opts = DoglegOptions {
        max_iter: 40,
        ..Default::default()
    };
    dogleg(&problem, &start, &opts).unwrap().x
}

fn scene() -> (Vec<DVec3>, Renderer, Camera) {
    let mesh = uv_sphere(12, 16);
    let renderer = Renderer::new(mesh.faces, Box::new(CpuRasterizer::default()));
    let mut camera = Camera::pinhole(50.0, 48, 36);
    camera.t = DVec3::new(0.0, 0.0, 3.5);
    (mesh.verts, renderer, camera)
}

/// Offset of the start from the optimum (t = 0): 30 % of the radius sideways, 25 % up and
/// 0.4 m (11 %) too far, so the silhouettes overlap only partly (the fit's parameter vector).
const START: [f64; 3] = [0.3, -0.25, 0.4];

#[test]
fn silhouette_gradient_lives_on_boundary_pixels_only() {
    let (verts, renderer, camera) = scene();
    let moved: Vec<DVec3> = verts.iter().map(|&v| v + DVec3::from(START)).collect();
    let frame = renderer
        .render(&camera, &moved, Attributes::Silhouette)
        .unwrap();
    let wrt = Wrt {
        vertices: true,
        ..Default::default()
    };
    let j = renderer.jacobians(&frame, &moved, wrt).unwrap();
    let j = j.vertices.unwrap();
    let b = &frame.buffers;
    let row_nonzero = |p: usize| {
        j.values[j.indptr[p]..j.indptr[p + 1]]
            .iter()
            .any(|&v| v != 0.0)
    };
    let on_boundary = (0..b.len()).filter(|&p| b.boundary[p] != 0).count();
    let moving = (0..b.len()).filter(|&p| row_nonzero(p)).count();
    assert!(on_boundary > 50, "{on_boundary} boundary pixels");
    assert!(
        moving > on_boundary / 2,
        "{moving} of {on_boundary} rows move"
    );
    for p in 0..b.len() {
        assert!(
            b.boundary[p] != 0 || !row_nonzero(p),
            "pixel {p} ({:?}) is not a boundary pixel but has a derivative",
            b.class[p]
        );
    }
}

#[test]
fn silhouette_fit_converges_only_with_boundary_derivatives() {
    let (verts, renderer, camera) = scene();
    let observed = renderer
        .render(&camera, &verts, Attributes::Silhouette)
        .unwrap()
        .image;
    let node = SceneNode {
        renderer: &renderer,
        camera,
        appearance: Appearance::Silhouette,
        num_vertices: verts.len(),
        camera_is_input: false,
        observed: Some(observed),
    };
    let start = START;
    let with = fit(&node, &verts, start);
    let err = with.iter().map(|v| v * v).sum::<f64>().sqrt();
    assert!(
        err < 0.03,
        "with boundary derivatives the fit must converge: t = {with:?}"
    );

    let without = fit(&WithoutBoundary(node), &verts, start);
    let moved = without
        .iter()
        .zip(&start)
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        .sqrt();
    assert!(
        moved < 1e-9,
        "without boundary derivatives nothing may move: t = {without:?}"
    );
    let left = without.iter().map(|v| v * v).sum::<f64>().sqrt();
    assert!(
        left > 0.4,
        "without boundary derivatives the fit stays far off: {left}"
    );
}
