//! The geometry energy of Eqs 4.3–4.6 as residuals of the body and camera unknowns
//! `[β | θ₁ | t₁ | … | θₙ | tₙ | colour offset]` (albedo and light held fixed, see
//! [`crate::appearance`] for their half of the alternation):
//!
//! - depth `E_D`, two forms, each residual mapped to `r (r² + 1)^((ρ−2)/4)` so its square is a
//!   smoothed `|r|^ρ` (ρ annealed from 2 to 1 by the fit): point-to-plane distances of the
//!   person's depth points to the body surface seen through their pixels (always), and optionally
//!   rendered depth (the background shot behind the body) minus observed depth, in
//!   units of `σ_depth`, Gaussian-pyramid levels;
//! - colour `E_C`: lit albedo rendered by the colour camera (depth camera + offset) over the
//!   observed colour image, minus that image, in units of `σ_color`, pyramid levels;
//! - floor `E_F`: each foot stands on the background's floor plane (its lowest footpad vertex
//!   on it, none below);
//! - priors `E_S`, `E_P`: `β` and the non-root pose over their standard deviations, and a weak
//!   one keeping the offset near its guess (and the problem regular while colour is off).

use std::ops::Range;

use bodykit_autodiff::{Array, AutodiffError, Scalar};
use bodykit_smpl::points::from_flat;
use bodykit_smpl::{BodyNode, Model};
use glam::DVec3;

use crate::error::RgbdError;
use crate::images::Capture;
use crate::nearest::Grid;
use crate::points::{depth_pixels, pixel_point, Plane};
use bodykit_dr::camera::Camera;
use bodykit_dr::image::Image;
use bodykit_dr::image_ops::{gaussian_pyramid, Normalization};
use bodykit_dr::light::{Light, SphericalHarmonics};
use bodykit_dr::normals::vertex_normals;
use bodykit_dr::raster::{CpuRasterizer, RasterBuffers, RasterInput, Rasterizer};
use bodykit_dr::render::{Appearance, Background, Renderer, SceneNode};

/// Depth points farther than this from their model correspondence cost a constant (metres).
const POINT_GATE: f64 = 0.1;

/// Which unknowns a solve moves (the others are held).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Unknowns {
    /// The root rotation and translation of each view.
    Rigid,
    /// Shape, and pose and translation of each view.
    Body,
    /// The colour-camera offset (informative only with the colour term).
    Offset,
    /// Everything.
    All,
}

impl Unknowns {
    /// A short name for reports.
    pub fn name(self) -> &'static str {
        match self {
            Unknowns::Rigid => "rigid",
            Unknowns::Body => "body",
            Unknowns::Offset => "colour offset",
            Unknowns::All => "body and offset",
        }
    }
}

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
    /// The person's depth points (world coordinates) and their pixels (row-major).
    points: Vec<DVec3>,
    pixels: Vec<usize>,
}

/// Everything the geometry residuals need at one scale of the capture.
pub struct GeometryEnergy<'m> {
    /// The capture at this scale.
    pub capture: Capture,
    /// The floor of the background shot.
    pub floor: Plane,
    /// Footpad vertex indices of each foot.
    pub feet: [Vec<usize>; 2],
    /// Weights of the terms.
    pub weights: Weights,
    /// Gaussian-pyramid levels of the image terms.
    pub levels: usize,
    /// Robust exponent of the depth term.
    pub rho: f64,
    /// Whether the colour term (and the offset) takes part.
    pub use_color: bool,
    /// Whether the rendered-depth image term takes part (the point term always does).
    pub use_depth_image: bool,
    /// Albedo and light, held fixed in the geometry solves.
    pub appearance: Appearances,
    body: BodyNode<'m>,
    body_faces: Vec<[u32; 3]>,
    raster: CpuRasterizer,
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
        feet: [Vec<usize>; 2],
        appearance: Appearances,
    ) -> Result<Self, RgbdError> {
        let body = BodyNode::new(model, num_betas, None).map_err(RgbdError::Model)?;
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
                let pixels = depth_pixels(obs, |p| mask[p]);
                let points = pixels
                    .iter()
                    .map(|&p| pixel_point(&capture.cameras.depth, obs, p))
                    .collect();
                ViewScene {
                    points,
                    pixels,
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
            body,
            body_faces: model.faces.clone(),
            raster: CpuRasterizer::default(),
            num_betas,
            num_pose: 3 * model.num_joints(),
            num_vertices: model.num_vertices(),
            views,
        })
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

    /// Ranges of the unknown blocks (`β`, then per view `θ` and `t`, then the offset) in the
    /// full vector.
    fn blocks(&self) -> Vec<Range<usize>> {
        let mut o = 0;
        self.shapes()
            .iter()
            .map(|s| {
                o += s[0];
                o - s[0]..o
            })
            .collect()
    }

    /// The free entries of `unknowns` as ranges of the full vector, none crossing a block.
    pub fn free_ranges(&self, unknowns: Unknowns) -> Vec<Range<usize>> {
        let blocks = self.blocks();
        let last = blocks.len() - 1;
        blocks
            .into_iter()
            .enumerate()
            .filter_map(|(b, r)| {
                // blocks: β, then θᵢ (odd) and tᵢ (even) per view, then the offset
                let (pose, offset) = (b % 2 == 1 && b != last, b == last);
                match unknowns {
                    Unknowns::Rigid if pose => Some(r.start..r.start + 3),
                    Unknowns::Rigid => (b > 0 && !offset).then_some(r),
                    Unknowns::Body => (!offset).then_some(r),
                    Unknowns::Offset => offset.then_some(r),
                    Unknowns::All => Some(r),
                }
            })
            .collect()
    }

    /// The unknowns as arrays: the entries in `free` from `x` (one array per range), the rest
    /// constants from `full`.
    pub fn subset_vars(&self, full: &[f64], free: &[Range<usize>], x: &[Array]) -> Vec<Array> {
        let c = |r: Range<usize>| Array::vector(full[r].to_vec());
        self.blocks()
            .into_iter()
            .map(|block| {
                let mut pieces = Vec::new();
                let mut at = block.start;
                for (r, xr) in free.iter().zip(x) {
                    if r.start >= block.start && r.end <= block.end {
                        if at < r.start {
                            pieces.push(c(at..r.start));
                        }
                        pieces.push(xr.clone());
                        at = r.end;
                    }
                }
                if at < block.end {
                    pieces.push(c(at..block.end));
                }
                Array::concat(&pieces.iter().collect::<Vec<_>>())
            })
            .collect()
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
            for foot in &self.feet {
                parts.push(self.floor_residuals(&v, foot)?);
            }
            let body_pose: Vec<usize> = (3..self.num_pose).collect();
            parts.push(vars[1 + 2 * i].take(&body_pose)?.scale(1.0 / w.sigma_pose));
        }
        parts.push(vars[0].scale(1.0 / w.sigma_shape));
        let guess = Array::vector(self.capture.cameras.color_offset_guess.as_ref().to_vec());
        parts.push(offset.sub(&guess)?.scale(1.0 / w.sigma_offset));
        Ok(Array::concat(&parts.iter().collect::<Vec<_>>()))
    }

    /// Floor contact of one foot: the signed floor distances of its footpad vertices that are
    /// below the floor or lowest (the contact), in units of `σ_floor`; the others, free to lift
    /// (a heel, the arch, a shape's curved sole), give 0. Which vertices count is decided at the
    /// current vertices and held in the derivative; the cost stays continuous.
    fn floor_residuals(&self, v: &Array, foot: &[usize]) -> Result<Array, AutodiffError> {
        let normal = Array::constant(self.floor.normal.as_ref().to_vec(), &[3, 1])?;
        let dist = v
            .reshape(&[self.num_vertices, 3])?
            .rows(foot)?
            .matmul(&normal)?
            .add(&Array::scalar(self.floor.offset))?
            .reshape(&[foot.len()])?;
        let d = dist.value();
        let lowest = d.iter().copied().fold(f64::INFINITY, f64::min);
        let mask = d
            .iter()
            .map(|&x| {
                if x < 0.0 || x == lowest {
                    1.0 / self.weights.sigma_floor
                } else {
                    0.0
                }
            })
            .collect();
        dist.mul(&Array::vector(mask))
    }

    /// Point-to-plane distances of the person's depth points to the model surface, in units of
    /// `σ_depth`. A point's correspondence is the body surface seen through its own pixel (the
    /// visible triangle at its barycentrics, from rasterising the current body: projective
    /// association, as a depth camera measures along rays), else, where the body does not
    /// cover the pixel, the nearest camera-facing vertex (which pulls the silhouette out).
    /// Correspondences and normals are taken at the current vertices and held in the
    /// derivative, as in ICP. Nearest-vertex association alone biases a convex body inwards:
    /// depth noise moves a point along its ray, its nearest vertex slides sideways, and the
    /// surface curves away behind that vertex's tangent plane.
    fn point_residuals(&self, view: &ViewScene, v: &Array) -> Result<Array, AutodiffError> {
        let n = self.num_vertices;
        let verts = from_flat(v.value());
        let normals = vertex_normals(&verts, &self.body_faces)?.normals;
        let cam = &self.capture.cameras.depth;
        let eye = cam.centre();
        let front = (0..n).filter(|&i| normals[i].dot(eye - verts[i]) > 0.0);
        let grid = Grid::new(&verts, front);
        let s = 1.0 / self.weights.sigma_depth;
        let raster = self.rasterize(cam, &verts)?;
        // per point: three (vertex, weight) corners of its surface point and the plane normal
        let m = view.points.len();
        let mut corners = Vec::with_capacity(3 * m);
        let mut weights = Vec::with_capacity(9 * m);
        let mut target = Vec::with_capacity(m);
        for (&p, &px) in view.points.iter().zip(&view.pixels) {
            let (idx, bary, normal) = match raster.face(px) {
                Some(f) => {
                    let c = self.body_faces[f].map(|i| i as usize);
                    let b = raster.bary[px].map(f64::from);
                    let e = (verts[c[1]] - verts[c[0]]).cross(verts[c[2]] - verts[c[0]]);
                    (c, b, e / e.length().max(1e-12))
                }
                None => {
                    let i = grid.nearest(p).unwrap_or(0);
                    ([i; 3], [1.0, 0.0, 0.0], normals[i])
                }
            };
            let at = (0..3).fold(DVec3::ZERO, |at, k| at + bary[k] * verts[idx[k]]);
            // correspondences beyond the gate (mixed pixels at depth edges, clutter) count as a
            // constant `gate / σ` (a truncated quadratic: moving away cannot shed points)
            let inside = p.distance_squared(at) < POINT_GATE * POINT_GATE;
            for k in 0..3 {
                corners.push(idx[k]);
                let w = if inside {
                    normal * bary[k] * s
                } else {
                    DVec3::ZERO
                };
                weights.extend_from_slice(w.as_ref());
            }
            target.push(if inside {
                p.dot(normal) * s
            } else {
                -POINT_GATE * s
            });
        }
        let ones = Array::constant(vec![1.0; 3], &[3, 1])?;
        v.reshape(&[n, 3])?
            .rows(&corners)?
            .mul(&Array::constant(weights, &[3 * m, 3])?)?
            .matmul(&ones)?
            .reshape(&[m, 3])?
            .matmul(&ones)?
            .reshape(&[m])?
            .sub(&Array::vector(target))
    }

    /// The body at `verts` rasterised by `camera` (visible triangle and barycentrics per pixel).
    fn rasterize(&self, camera: &Camera, verts: &[DVec3]) -> Result<RasterBuffers, AutodiffError> {
        let projected = camera.project(verts)?.raster_vertices();
        Ok(self.raster.rasterize(&RasterInput {
            verts: &projected,
            faces: &self.body_faces,
            width: camera.width,
            height: camera.height,
        })?)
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
        let color_cam = self.capture.cameras.color_at(DVec3::ZERO);
        let verts = from_flat(v.value());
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
