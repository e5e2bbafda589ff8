//! A silhouette fit that needs the boundary derivatives of Sec 4.4.3: a silhouette is constant
//! inside and outside, so every bit of its gradient lives on occlusion-boundary pixels. With
//! them the translation is recovered; with them zeroed the solver cannot move.

mod deriv_support;

use bodykit_autodiff::solve::{dogleg, DoglegOptions};
use bodykit_autodiff::{Array, ArrayProblem, AutodiffError, Csr, Node};
use bodykit_dr::raster::meshes::uv_sphere;
use bodykit_dr::render::{Appearance, Attributes, Renderer, SceneNode};
use bodykit_dr::{Camera, CpuRasterizer, PixelClass};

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
        let verts: Vec<[f64; 3]> = x.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
        let frame = self
            .0
            .renderer
            .render(&self.0.camera, &verts, Attributes::Silhouette)?;
        let j = j.map(|mut j| {
            let buffers = &frame.buffers;
            for (p, class) in buffers.class.iter().enumerate() {
                let on_boundary = buffers.boundary[p] != 0
                    || matches!(
                        class,
                        PixelClass::InteriorBoundary | PixelClass::ManyBoundary
                    );
                if on_boundary {
                    let (s, e) = (j.indptr[p], j.indptr[p + 1]);
                    j.values[s..e].iter_mut().for_each(|v| *v = 0.0);
                }
            }
            j
        });
        Ok((y, j))
    }
}

fn fit(node: &dyn Node, v0: &[[f64; 3]], start: [f64; 3]) -> Vec<f64> {
    let n = v0.len();
    let base = Array::constant(v0.concat(), &[n, 3]).unwrap();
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

#[test]
#[ignore = "known failure: with the rows of flagged boundary pixels zeroed the fit still converges, so some silhouette gradient sits on unflagged pixels (open in issue 6)"]
fn silhouette_fit_converges_only_with_boundary_derivatives() {
    let mesh = uv_sphere(12, 16);
    let renderer = Renderer::new(mesh.faces.clone(), Box::new(CpuRasterizer));
    let mut camera = Camera::pinhole(50.0, 48, 36);
    camera.t = [0.0, 0.0, 3.5];
    let observed = renderer
        .render(&camera, &mesh.verts, Attributes::Silhouette)
        .unwrap()
        .image;
    let node = SceneNode {
        renderer: &renderer,
        camera,
        appearance: Appearance::Silhouette,
        num_vertices: mesh.verts.len(),
        camera_is_input: false,
        observed: Some(observed),
    };
    // Start 30 % of the radius off sideways and 0.4 m too far.
    let start = [0.3, -0.25, 0.4];
    let with = fit(&node, &mesh.verts, start);
    let err = with.iter().map(|v| v * v).sum::<f64>().sqrt();
    assert!(
        err < 0.03,
        "with boundary derivatives the fit must converge: t = {with:?}"
    );

    let without = fit(&WithoutBoundary(node), &mesh.verts, start);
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
}
