//! The geometry energy of Eqs 4.3–4.6 as residuals of the body and camera unknowns
//! `[β | θ₁ | t₁ | … | θₙ | tₙ | colour offset]` (albedo and light held fixed, see
//! [`crate::rgbd::appearance`] for their half of the alternation):
//!
//! - depth `E_D`, two forms, each residual mapped to `r (r² + 1)^((ρ−2)/4)` so its square is a
//!   smoothed `|r|^ρ` (ρ annealed from 2 to 1 by the fit): point-to-plane distances of the
//!   person's depth points to their nearest model vertices (always), and optionally
//!   rendered depth (the background shot behind the body) minus observed depth, in
//!   units of `σ_depth`, Gaussian-pyramid levels;
//! - colour `E_C`: lit albedo rendered by the colour camera (depth camera + offset) over the
//!   observed colour image, minus that image, in units of `σ_color`, pyramid levels;
//! - floor `E_F`: signed distances of footpad vertices to the background's floor plane;
//! - priors `E_S`, `E_P`: `β` and the non-root pose over their standard deviations, and a weak
//!   one keeping the offset near its guess (and the problem regular while colour is off).

use bodykit_autodiff::{Array, AutodiffError, Scalar};
use bodykit_smpl::{BodyNode, Model};

use crate::image_ops::{gaussian_pyramid, Image, Normalization};
use crate::light::{Light, SphericalHarmonics};
use crate::normals::vertex_normals;
use crate::raster::CpuRasterizer;
use crate::render::{Appearance, Background, Renderer, SceneNode};
use crate::rgbd::images::Capture;
use crate::rgbd::nearest::Grid;
use crate::rgbd::points::{camera_centre, depth_points, Plane};
use crate::DrError;

/// Depth points farther than this from their nearest model vertex cost a constant (metres).
const POINT_GATE: f64 = 0.1;

/// Noise scales and prior widths of the energy terms.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Weights {
    /// Depth noise, metres.
    pub sigma_depth: f64,
    /// Colour noise, intensity units.
    pub sigma_color: f64,
    /// Foot-to-floor tolerance, metres.
    pub sigma_floor: f64,
    /// Prior standard deviation of each β (the model's β are unit Gaussian).
    pub sigma_shape: f64,
    /// Prior standard deviation of each non-root pose angle, radians.
    pub sigma_pose: f64,
    /// Prior standard deviation of the colour offset around its guess, metres.
    pub sigma_offset: f64,
}

impl Default for Weights {
    fn default() -> Self {
        Weights {
            sigma_depth: 0.01,
            sigma_color: 0.05,
            sigma_floor: 0.01,
            sigma_shape: 1.0,
            sigma_pose: 0.5,
            sigma_offset: 0.05,
        }
    }
}

/// Albedo and light, fixed while the geometry moves.
#[derive(Clone, Debug, PartialEq)]
pub struct Appearances {
    /// Per-vertex RGB albedo.
    pub albedo: Vec<[f64; 3]>,
    /// SH coefficients (white light).
    pub sh: [f64; 9],
}

/// One view's renderers and observations at one image scale.
struct ViewScene {
    depth: Renderer,
    color: Renderer,
    /// Observed depth with holes filled from the background.
    depth_obs: Image,
    /// `1/σ_depth` where observed and background depth exist, 0 elsewhere.
    depth_weight: Vec<f64>,
    color_obs: Image,
    /// The person's depth points (world coordinates).
    points: Vec<[f64; 3]>,
}

/// Everything the geometry residuals need at one scale of the capture.
pub struct GeometryEnergy<'m> {
    pub capture: Capture,
    pub floor: Plane,
    /// Footpad vertex indices.
    pub feet: Vec<usize>,
    pub weights: Weights,
    /// Gaussian-pyramid levels of the image terms.
    pub levels: usize,
    /// Robust exponent of the depth term.
    pub rho: f64,
    /// Whether the colour term (and the offset) takes part.
    pub use_color: bool,
    /// Whether the rendered-depth image term takes part (the point-to-surface term always does).
    pub use_depth_image: bool,
    pub appearance: Appearances,
    model: &'m Model,
    body: BodyNode<'m>,
    body_faces: Vec<[u32; 3]>,
    num_betas: usize,
    num_pose: usize,
    num_vertices: usize,
    views: Vec<ViewScene>,
}

impl<'m> GeometryEnergy<'m> {
    /// Prepares the renderers of every view of `capture` (already at the fit's scale).
    pub fn new(
        model: &'m Model,
        num_betas: usize,
        capture: Capture,
        floor: Plane,
        feet: Vec<usize>,
        appearance: Appearances,
    ) -> Result<Self, DrError> {
        let body = BodyNode::new(model, num_betas, None)
            .map_err(|e| DrError::invalid("body model", e.to_string()))?;
        let weights = Weights::default();
        let views = (0..capture.num_views())
            .map(|i| {
                let (obs, bg) = (&capture.depth[i], &capture.background);
                let filled: Vec<f64> = bg
                    .data
                    .iter()
                    .zip(&obs.data)
                    .map(|(&b, &d)| if b > 0.0 { b } else { d })
                    .collect();
                let depth_obs = Image {
                    data: obs
                        .data
                        .iter()
                        .zip(&filled)
                        .map(|(&d, &b)| if d > 0.0 { d } else { b })
                        .collect(),
                    ..obs.clone()
                };
                let depth_weight = obs
                    .data
                    .iter()
                    .zip(&filled)
                    .map(|(&d, &b)| if d > 0.0 && b > 0.0 { 1.0 } else { 0.0 })
                    .collect();
                let bg_img = Image {
                    data: filled,
                    ..bg.clone()
                };
                let faces = model.faces.clone();
                let mask = capture.person_mask(i);
                let points = depth_points(&capture.cameras.depth, obs, |p| mask[p]);
                ViewScene {
                    points,
                    depth: Renderer::new(faces.clone(), Box::new(CpuRasterizer::default()))
                        .with_background(Background::Image(bg_img)),
                    color: Renderer::new(faces, Box::new(CpuRasterizer::default()))
                        .with_background(Background::Image(capture.color[i].clone())),
                    depth_obs,
                    depth_weight,
                    color_obs: capture.color[i].clone(),
                }
            })
            .collect();
        Ok(GeometryEnergy {
            capture,
            floor,
            feet,
            weights,
            levels: 3,
            rho: 2.0,
            use_color: false,
            use_depth_image: true,
            appearance,
            model,
            body,
            body_faces: model.faces.clone(),
            num_betas,
            num_pose: 3 * model.num_joints(),
            num_vertices: model.num_vertices(),
            views,
        })
    }

    /// The body model.
    pub fn model(&self) -> &'m Model {
        self.model
    }

    /// Shapes of the unknowns: `β`, then per view `θ` and `t`, then the colour offset.
    pub fn shapes(&self) -> Vec<Vec<usize>> {
        let mut s = vec![vec![self.num_betas]];
        for _ in 0..self.views.len() {
            s.push(vec![self.num_pose]);
            s.push(vec![3]);
        }
        s.push(vec![3]);
        s
    }

    /// Shapes and values of the rigid unknowns `[r₁ | t₁ | … | rₙ | tₙ]` (root rotation and
    /// translation per view) taken from the full unknowns `full`.
    pub fn rigid_shapes(&self, full: &[f64]) -> (Vec<Vec<usize>>, Vec<f64>) {
        let mut x = Vec::new();
        for i in 0..self.views.len() {
            let o = self.num_betas + i * (self.num_pose + 3);
            x.extend_from_slice(&full[o..o + 3]);
            x.extend_from_slice(&full[o + self.num_pose..o + self.num_pose + 3]);
        }
        (vec![vec![3]; 2 * self.views.len()], x)
    }

    /// The full unknowns (as arrays) with the rigid ones from `rigid` and the rest fixed at
    /// `full`.
    pub fn rigid_vars(&self, full: &[f64], rigid: &[Array]) -> Result<Vec<Array>, AutodiffError> {
        let c = |r: std::ops::Range<usize>| Array::vector(full[r].to_vec());
        let (nb, k3) = (self.num_betas, self.num_pose);
        let mut v = vec![c(0..nb)];
        for i in 0..self.views.len() {
            let o = nb + i * (k3 + 3);
            v.push(Array::concat(&[&rigid[2 * i], &c(o + 3..o + k3)]));
            v.push(rigid[2 * i + 1].clone());
        }
        v.push(c(full.len() - 3..full.len()));
        Ok(v)
    }

    /// The full unknowns with the rigid ones replaced by `rigid`.
    pub fn rigid_full(&self, full: &[f64], rigid: &[f64]) -> Vec<f64> {
        let mut x = full.to_vec();
        for i in 0..self.views.len() {
            let o = self.num_betas + i * (self.num_pose + 3);
            x[o..o + 3].copy_from_slice(&rigid[6 * i..6 * i + 3]);
            x[o + self.num_pose..o + self.num_pose + 3]
                .copy_from_slice(&rigid[6 * i + 3..6 * i + 6]);
        }
        x
    }

    /// Vertices of view `i` as a differentiable array.
    pub fn vertices(&self, vars: &[Array], i: usize) -> Result<Array, AutodiffError> {
        Array::concat(&[&vars[0], &vars[1 + 2 * i], &vars[2 + 2 * i]]).apply(&self.body)
    }

    /// All residuals at the unknowns `vars` (shapes per [`GeometryEnergy::shapes`]).
    pub fn residuals(&self, vars: &[Array]) -> Result<Array, AutodiffError> {
        let w = self.weights;
        let n = self.num_vertices;
        let offset = &vars[vars.len() - 1];
        let mut parts = Vec::new();
        for (i, view) in self.views.iter().enumerate() {
            let v = self.vertices(vars, i)?;
            let rho = self.rho;
            if self.use_depth_image {
                let cam = &self.capture.cameras.depth;
                let depth = SceneNode {
                    renderer: &view.depth,
                    camera: cam.clone(),
                    appearance: Appearance::Depth,
                    num_vertices: n,
                    camera_is_input: false,
                    observed: Some(view.depth_obs.clone()),
                };
                let mask = Array::vector(
                    view.depth_weight
                        .iter()
                        .map(|m| m / w.sigma_depth)
                        .collect(),
                );
                let d = v.apply(&depth)?.mul(&mask)?;
                let size = (view.depth_obs.width, view.depth_obs.height, 1);
                let d = gaussian_pyramid(&d, size, self.levels, Normalization::Sse)?
                    .map(|r| r * (r * r + 1.0).powf((rho - 2.0) / 4.0));
                parts.push(d);
            }
            parts.push(
                self.point_residuals(view, &v)?
                    .map(|r| r * (r * r + 1.0).powf((rho - 2.0) / 4.0)),
            );
            if self.use_color {
                parts.push(self.color_residuals(view, &v, offset)?);
            }
            let feet = v.reshape(&[n, 3])?.rows(&self.feet)?;
            let normal = Array::constant(self.floor.normal.to_vec(), &[3, 1])?;
            let dist = feet
                .matmul(&normal)?
                .add(&Array::scalar(self.floor.offset))?
                .scale(1.0 / w.sigma_floor);
            parts.push(dist.reshape(&[self.feet.len()])?);
            let body_pose: Vec<usize> = (3..self.num_pose).collect();
            parts.push(vars[1 + 2 * i].take(&body_pose)?.scale(1.0 / w.sigma_pose));
        }
        parts.push(vars[0].scale(1.0 / w.sigma_shape));
        let guess = Array::vector(self.capture.cameras.color_offset_guess.to_vec());
        parts.push(offset.sub(&guess)?.scale(1.0 / w.sigma_offset));
        Ok(Array::concat(&parts.iter().collect::<Vec<_>>()))
    }

    /// Point-to-plane distances of the person's depth points to their nearest camera-facing
    /// model vertices (within [`POINT_GATE`]) (correspondences and normals taken at the current vertices, held
    /// constant in the derivative, as in ICP), in units of `σ_depth`.
    fn point_residuals(&self, view: &ViewScene, v: &Array) -> Result<Array, AutodiffError> {
        let n = self.num_vertices;
        let verts: Vec<[f64; 3]> = v
            .value()
            .chunks_exact(3)
            .map(|c| [c[0], c[1], c[2]])
            .collect();
        let normals = vertex_normals(&verts, &self.body_faces)?.normals;
        let eye = camera_centre(&self.capture.cameras.depth);
        let front = (0..n).filter(|&i| {
            (0..3)
                .map(|a| normals[i][a] * (eye[a] - verts[i][a]))
                .sum::<f64>()
                > 0.0
        });
        let grid = Grid::new(&verts, front);
        let nearest: Vec<usize> = view
            .points
            .iter()
            .map(|&p| grid.nearest(p).unwrap_or(0))
            .collect();
        let m = nearest.len();
        // correspondences beyond the gate (mixed pixels at depth edges, clutter) count as a
        // constant `gate / σ` (a truncated quadratic: moving away cannot shed points)
        let s = 1.0 / self.weights.sigma_depth;
        let inside: Vec<bool> = view
            .points
            .iter()
            .zip(&nearest)
            .map(|(p, &i)| {
                (0..3).map(|a| (p[a] - verts[i][a]).powi(2)).sum::<f64>() < POINT_GATE.powi(2)
            })
            .collect();
        let nrm: Vec<f64> = nearest
            .iter()
            .zip(&inside)
            .flat_map(|(&i, &ok)| normals[i].map(|c| if ok { c * s } else { 0.0 }))
            .collect();
        let target: Vec<f64> = view
            .points
            .iter()
            .zip(&nearest)
            .zip(&inside)
            .map(|((p, &i), &ok)| {
                if ok {
                    (0..3).map(|a| p[a] * normals[i][a] * s).sum()
                } else {
                    -POINT_GATE * s
                }
            })
            .collect();
        let ones = Array::constant(vec![1.0; 3], &[3, 1])?;
        v.reshape(&[n, 3])?
            .rows(&nearest)?
            .mul(&Array::constant(nrm, &[m, 3])?)?
            .matmul(&ones)?
            .reshape(&[m])?
            .sub(&Array::vector(target))
    }

    /// Colour residuals of one view: lit albedo through the colour camera at `offset`. The
    /// shading is evaluated at the current vertices but held constant in the derivative (the
    /// image moves with the projection; its change through the normals is left to the next
    /// linearisation), which keeps the Jacobian as sparse as a flat-coloured render's.
    fn color_residuals(
        &self,
        view: &ViewScene,
        v: &Array,
        offset: &Array,
    ) -> Result<Array, AutodiffError> {
        let color_cam = self.capture.cameras.color_at([0.0; 3]);
        let verts: Vec<[f64; 3]> = v
            .value()
            .chunks_exact(3)
            .map(|c| [c[0], c[1], c[2]])
            .collect();
        let light = SphericalHarmonics {
            coeffs: self.appearance.sh,
            color: [1.0; 3],
        };
        let shading = light.shade(&verts, &self.body_faces, &self.appearance.albedo, false)?;
        let scene = SceneNode {
            renderer: &view.color,
            camera: color_cam.clone(),
            appearance: Appearance::Colors(shading.colors),
            num_vertices: self.num_vertices,
            camera_is_input: true,
            observed: Some(view.color_obs.clone()),
        };
        let p = color_cam.params();
        let intrinsics = Array::vector(p[..12].to_vec());
        let t = offset.add(&Array::vector(p[12..].to_vec()))?;
        let img = Array::concat(&[v, &intrinsics, &t]).apply(&scene)?;
        let size = (view.color_obs.width, view.color_obs.height, 3);
        Ok(
            gaussian_pyramid(&img, size, self.levels, Normalization::Sse)?
                .scale(1.0 / self.weights.sigma_color),
        )
    }
}
