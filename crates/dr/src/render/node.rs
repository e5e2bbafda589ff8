//! A rendered scene as a [`Node`]: input `x = [V (3N) | light params | camera (15)]`, output the
//! image (minus an observed image if given), Jacobian by the chain rule of Sec 4.4 including
//! the lighting's dependence on the vertices. Compose it with a parameterisation of `V` (pose,
//! body model) to get a `LeastSquares` problem.

use bodykit_autodiff::{AutodiffError, Csr, Node};
use glam::DVec3;

use crate::camera::{Camera, NUM_CAMERA_PARAMS};
use crate::image::Image;
use crate::light::Light;
use crate::render::{Attributes, Renderer, Wrt};
use crate::DrError;

impl From<DrError> for AutodiffError {
    fn from(e: DrError) -> Self {
        AutodiffError::invalid("renderer", e.to_string())
    }
}

/// How vertices get their attributes in a [`SceneNode`].
pub enum Appearance {
    /// Fixed per-vertex colours.
    Colors(Vec<[f64; 3]>),
    /// `albedo ⊙ light`, the light's parameters being inputs of the node.
    Lit {
        /// The light model (its current parameters are ignored: they come from `x`).
        light: Box<dyn Light>,
        /// Per-vertex albedo.
        albedo: Vec<[f64; 3]>,
    },
    /// Camera-space depth.
    Depth,
    /// 1 on geometry.
    Silhouette,
}

/// A renderer, a camera and an appearance, seen as a function of vertices, light parameters and
/// (optionally) the camera.
pub struct SceneNode<'a> {
    /// Draws the triangles.
    pub renderer: &'a Renderer,
    /// The camera (its parameters are replaced by `x` when `camera_is_input`).
    pub camera: Camera,
    /// How vertices are coloured.
    pub appearance: Appearance,
    /// Number of vertices `N`.
    pub num_vertices: usize,
    /// Whether the 15 camera parameters are the last inputs.
    pub camera_is_input: bool,
    /// Subtracted from the image, so the output is a residual `f − observed`.
    pub observed: Option<Image>,
}

impl SceneNode<'_> {
    fn num_light_params(&self) -> usize {
        match &self.appearance {
            Appearance::Lit { light, .. } => light.num_params(),
            _ => 0,
        }
    }

    /// Renders at `x` and returns the image and, if asked, `∂image/∂x`.
    pub fn render(&self, x: &[f64], jacobian: bool) -> Result<(Image, Option<Csr>), DrError> {
        let n = self.num_vertices;
        if x.len() != self.input_len() {
            return Err(DrError::invalid(
                "scene input",
                format!("expected {} values, found {}", self.input_len(), x.len()),
            ));
        }
        let verts: &[DVec3] = bytemuck::cast_slice(&x[..3 * n]);
        let nl = self.num_light_params();
        let camera = if self.camera_is_input {
            self.camera.with_params(&x[3 * n + nl..])?
        } else {
            self.camera.clone()
        };
        let (values, lit) = match &self.appearance {
            Appearance::Colors(c) => (c.concat(), None),
            Appearance::Lit { light, albedo } => {
                let light = with_params(light.as_ref(), &x[3 * n..3 * n + nl])?;
                let shading = light.shade(verts, &self.renderer.faces, albedo, jacobian)?;
                (shading.colors.concat(), Some(shading))
            }
            Appearance::Depth | Appearance::Silhouette => (Vec::new(), None),
        };
        let attrs = match &self.appearance {
            Appearance::Depth => Attributes::Depth,
            Appearance::Silhouette => Attributes::Silhouette,
            _ => Attributes::PerVertex {
                values: &values,
                channels: 3,
            },
        };
        let frame = self.renderer.render(&camera, verts, attrs)?;
        let img = &frame.image;
        if let Some(obs) = &self.observed {
            if (obs.width, obs.height, obs.channels) != (img.width, img.height, img.channels) {
                return Err(DrError::invalid(
                    "observed image",
                    format!(
                        "expected {}x{}x{}, found {}x{}x{}",
                        img.width, img.height, img.channels, obs.width, obs.height, obs.channels
                    ),
                ));
            }
        }
        let jac = if jacobian {
            let wrt = Wrt {
                vertices: true,
                camera: self.camera_is_input,
                attributes: lit.is_some(),
                texture: false,
            };
            let j = self.renderer.jacobians(&frame, verts, wrt)?;
            let mut dv = j.vertices.expect("requested");
            let mut blocks = Vec::new();
            if let (Some(shading), Some(da)) = (&lit, &j.attributes) {
                dv = dv.add(&da.matmul(shading.d_verts.as_ref().expect("requested"))?)?;
                blocks.push(da.matmul(shading.d_params.as_ref().expect("requested"))?);
            }
            blocks.insert(0, dv);
            if let Some(jc) = j.camera {
                blocks.push(jc);
            }
            Some(Csr::hstack(&blocks.iter().collect::<Vec<_>>())?)
        } else {
            None
        };
        // The Jacobians are done with the frame: its image becomes the output without a copy.
        let mut image = frame.image;
        if let Some(obs) = &self.observed {
            image
                .data
                .iter_mut()
                .zip(&obs.data)
                .for_each(|(a, b)| *a -= b);
        }
        Ok((image, jac))
    }
}

/// A copy of `light` with parameters `p`.
fn with_params(light: &dyn Light, p: &[f64]) -> Result<Box<dyn Light>, DrError> {
    let mut l = light.boxed_clone();
    l.set_params(p)?;
    Ok(l)
}

impl Node for SceneNode<'_> {
    fn input_len(&self) -> usize {
        3 * self.num_vertices
            + self.num_light_params()
            + if self.camera_is_input {
                NUM_CAMERA_PARAMS
            } else {
                0
            }
    }
    fn output_len(&self) -> usize {
        let c = match self.appearance {
            Appearance::Colors(_) | Appearance::Lit { .. } => 3,
            Appearance::Depth | Appearance::Silhouette => 1,
        };
        self.camera.width as usize * self.camera.height as usize * c
    }
    fn eval(&self, x: &[f64], jacobian: bool) -> Result<(Vec<f64>, Option<Csr>), AutodiffError> {
        let (img, j) = self.render(x, jacobian)?;
        Ok((img.data, j))
    }
}
