//! The renderers `f(V, C, A)` of thesis Sec 4.3: per pixel `f = T ⊙ Σ_k b_k A_k` over the
//! visible triangle (T = mipmapped texture or 1, A = per-vertex attributes), a background where
//! no geometry is, and the Jacobians of Sec 4.4.
//!
//! One renderer serves all image kinds, chosen by [`Attributes`]: per-vertex colours (optionally
//! textured), depth (A = camera-space z) and silhouette (A = 1). [`boundary_image`] shows the
//! occlusion-boundary pixels.

pub mod node;
pub mod texture;

pub use node::{Appearance, SceneNode};
pub use texture::Texture;

use std::borrow::Cow;

use bodykit_autodiff::sparse::Csr;
use glam::DVec3;
use rayon::prelude::*;

use crate::camera::{Camera, Projection};
use crate::deriv::{wrt_attributes, ScreenGradient};
use crate::image::Image;
use crate::normals::check_faces;
use crate::raster::{RasterBuffers, RasterInput, Rasterizer};
use crate::DrError;

/// Pixels per parallel task in the per-pixel loops.
const PAR_PIXELS: usize = 4096;

/// What is behind the geometry.
#[derive(Clone, Debug, PartialEq)]
pub enum Background {
    /// One value per channel (a single value is used for every channel).
    Constant(Vec<f64>),
    /// A full image of the render's size and channels (for depth: a depth image).
    Image(Image),
}

/// Per-vertex attributes `A` interpolated over the triangles.
#[derive(Clone, Copy, Debug)]
pub enum Attributes<'a> {
    /// `values[v * channels + c]`; multiplied by the texture if the renderer has one.
    PerVertex {
        /// The values, vertex-major.
        values: &'a [f64],
        /// Values per vertex.
        channels: usize,
    },
    /// Camera-space depth (1 channel, metres); the texture is not used.
    Depth,
    /// 1 on geometry (1 channel); the texture is not used.
    Silhouette,
}

/// A texture with per-face-corner texture coordinates (OBJ's `vt`/`ft`).
#[derive(Clone, Debug)]
pub struct TexturedSurface {
    /// The mipmapped texture; its channels must match the colour attributes.
    pub texture: Texture,
    /// Texture coordinates `(u, v)`, v up.
    pub vt: Vec<[f64; 2]>,
    /// Per face, the `vt` index of each corner.
    pub ft: Vec<[u32; 3]>,
}

/// Triangles, background, optional texture and the rasteriser that draws them.
pub struct Renderer {
    /// Triangles as vertex indices.
    pub faces: Vec<[u32; 3]>,
    /// What shows where no triangle is.
    pub background: Background,
    texture: Option<TexturedSurface>,
    rasterizer: Box<dyn Rasterizer + Send + Sync>,
}

/// Which Jacobians [`Renderer::jacobians`] computes.
#[derive(Clone, Copy, Debug, Default)]
pub struct Wrt {
    /// `∂f/∂V`, columns `3v + d`.
    pub vertices: bool,
    /// `∂f/∂C`, 15 columns in [`Camera::params`] order.
    pub camera: bool,
    /// `∂f/∂A`, columns `v * C + c` (per-vertex attributes only).
    pub attributes: bool,
    /// `∂f/∂texture`, columns of the base texture values (textured colour renders only).
    pub texture: bool,
}

/// Jacobians of a frame (rows `p * C + c`, pixels row-major), as asked for in [`Wrt`].
#[derive(Clone, Debug, Default)]
pub struct Jacobians {
    /// `∂f/∂V`.
    pub vertices: Option<Csr>,
    /// `∂f/∂C`.
    pub camera: Option<Csr>,
    /// `∂f/∂A`.
    pub attributes: Option<Csr>,
    /// `∂f/∂texture`.
    pub texture: Option<Csr>,
}

/// A rendered image plus everything its derivatives need.
#[derive(Clone, Debug)]
pub struct Frame {
    /// The image `f`.
    pub image: Image,
    /// Rasteriser output (triangle ids, barycentrics, boundary classes).
    pub buffers: RasterBuffers,
    /// Projected vertices and `∂U/∂V`.
    pub projection: Projection,
    /// The camera it was rendered with.
    pub camera: Camera,
    kind: Kind,
    /// Texture value per pixel and channel (textured renders).
    tex: Option<Vec<f64>>,
    /// Trilinear taps per pixel (textured renders; unused on background).
    taps: Vec<texture::Taps>,
    /// `Σ b_k A_k` per pixel and channel (textured renders).
    interp: Vec<f64>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    PerVertex,
    Depth,
    Silhouette,
}

impl Renderer {
    /// A renderer of `faces` drawn by `rasterizer`, black background, no texture.
    pub fn new(faces: Vec<[u32; 3]>, rasterizer: Box<dyn Rasterizer + Send + Sync>) -> Self {
        Renderer {
            faces,
            background: Background::Constant(vec![0.0]),
            texture: None,
            rasterizer,
        }
    }

    /// Sets the background.
    pub fn with_background(mut self, background: Background) -> Self {
        self.background = background;
        self
    }

    /// Adds a texture; errors unless `ft` has one entry per face and indexes `vt`, and every
    /// texture coordinate is finite.
    pub fn with_texture(mut self, surface: TexturedSurface) -> Result<Self, DrError> {
        if surface.ft.len() != self.faces.len() {
            return Err(DrError::invalid(
                "texture faces (ft)",
                format!(
                    "expected {} (one per face), found {}",
                    self.faces.len(),
                    surface.ft.len()
                ),
            ));
        }
        check_faces(&surface.ft, surface.vt.len())?;
        if let Some(i) = surface
            .vt
            .iter()
            .position(|t| !t[0].is_finite() || !t[1].is_finite())
        {
            return Err(DrError::invalid(
                "texture coordinates (vt)",
                format!("entry {i} is not finite"),
            ));
        }
        self.texture = Some(surface);
        Ok(self)
    }

    /// The texture, if any.
    pub fn texture(&self) -> Option<&TexturedSurface> {
        self.texture.as_ref()
    }

    /// Renders `verts` seen by `camera` with `attrs`.
    pub fn render(
        &self,
        camera: &Camera,
        verts: &[DVec3],
        attrs: Attributes,
    ) -> Result<Frame, DrError> {
        check_faces(&self.faces, verts.len())?;
        let projection = camera.project(verts)?;
        let (kind, channels, values): (Kind, usize, Cow<[f64]>) = match attrs {
            Attributes::PerVertex { values, channels } => {
                if channels == 0 || values.len() != verts.len() * channels {
                    return Err(DrError::invalid(
                        "vertex attributes",
                        format!(
                            "expected {} x {channels} values, found {}",
                            verts.len(),
                            values.len()
                        ),
                    ));
                }
                (Kind::PerVertex, channels, values.into())
            }
            Attributes::Depth => (Kind::Depth, 1, projection.depth.clone().into()),
            Attributes::Silhouette => (Kind::Silhouette, 1, vec![1.0; verts.len()].into()),
        };
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return Err(DrError::invalid(
                "vertex attributes",
                format!("value {i} is not finite"),
            ));
        }
        let textured = self.texture.as_ref().filter(|_| kind == Kind::PerVertex);
        if let Some(t) = textured {
            if t.texture.channels() != channels {
                return Err(DrError::invalid(
                    "texture",
                    format!(
                        "has {} channels but the attributes have {channels}",
                        t.texture.channels()
                    ),
                ));
            }
        }
        let (w, h) = (camera.width as usize, camera.height as usize);
        let bg = self.background_values(w, h, channels)?;
        let pix = projection.raster_vertices();
        let buffers = self.rasterizer.rasterize(&RasterInput {
            verts: &pix,
            faces: &self.faces,
            width: camera.width,
            height: camera.height,
        })?;
        if buffers.len() != w * h {
            return Err(DrError::invalid(
                "rasteriser output",
                format!("{} pixels for {w}x{h}", buffers.len()),
            ));
        }
        let c = channels;
        // Σ b_k A_k of the visible face (exactly 1 for silhouettes: f32 barycentrics summing to
        // 1 ± 1e-7 would give flat regions a noise gradient, and Gauss-Newton steps are
        // scale-free)
        let interpolate = |p: usize, out: &mut [f64]| match buffers.face(p) {
            _ if kind == Kind::Silhouette => out[0] = 1.0,
            Some(f) => {
                out.fill(0.0);
                let b = buffers.bary[p];
                for (k, &vi) in self.faces[f].iter().enumerate() {
                    let a = &values[vi as usize * c..][..c];
                    for (o, &a) in out.iter_mut().zip(a) {
                        *o += b[k] as f64 * a;
                    }
                }
            }
            None => {}
        };
        let mut data = vec![0.0; w * h * c];
        let (taps, tex, interp) = match textured {
            Some(t) => {
                let taps = self.texture_taps(t, &buffers, &projection);
                let mut tex = vec![0.0; w * h * c];
                let mut interp = vec![0.0; w * h * c];
                data.par_chunks_mut(c)
                    .zip(tex.par_chunks_mut(c))
                    .zip(interp.par_chunks_mut(c))
                    .zip(&taps)
                    .enumerate()
                    .with_min_len(PAR_PIXELS)
                    .for_each(|(p, (((out, tx), ip), tp))| {
                        if buffers.tri_id[p] == 0 {
                            out.copy_from_slice(&bg[(p * c) % bg.len()..][..c]);
                        } else {
                            interpolate(p, ip);
                            t.texture.sample(tp, tx);
                            out.iter_mut()
                                .zip(ip.iter().zip(tx.iter()))
                                .for_each(|(o, (a, t))| *o = a * t);
                        }
                    });
                (taps, Some(tex), interp)
            }
            None => {
                data.par_chunks_mut(c)
                    .enumerate()
                    .with_min_len(PAR_PIXELS)
                    .for_each(|(p, out)| {
                        if buffers.tri_id[p] == 0 {
                            out.copy_from_slice(&bg[(p * c) % bg.len()..][..c]);
                        } else {
                            interpolate(p, out);
                        }
                    });
                (Vec::new(), None, Vec::new())
            }
        };
        Ok(Frame {
            image: Image {
                width: w,
                height: h,
                channels: c,
                data,
            },
            buffers,
            projection,
            camera: camera.clone(),
            kind,
            tex,
            taps,
            interp,
        })
    }

    /// Background values: one per channel (constant) or per pixel and channel (image); value
    /// `i` of the image is `bg[i % bg.len()]` either way.
    fn background_values(&self, w: usize, h: usize, c: usize) -> Result<Cow<'_, [f64]>, DrError> {
        match &self.background {
            Background::Constant(v) if v.len() == c => Ok(Cow::Borrowed(v)),
            Background::Constant(v) if v.len() == 1 => Ok(Cow::Owned(vec![v[0]; c])),
            Background::Constant(v) => Err(DrError::invalid(
                "background",
                format!("expected 1 or {c} values, found {}", v.len()),
            )),
            Background::Image(img) if (img.width, img.height, img.channels) == (w, h, c) => {
                Ok(Cow::Borrowed(&img.data))
            }
            Background::Image(img) => Err(DrError::invalid(
                "background image",
                format!(
                    "expected {w}x{h}x{c}, found {}x{}x{}",
                    img.width, img.height, img.channels
                ),
            )),
        }
    }

    /// Trilinear taps per pixel: perspective-correct texture coordinates, level of detail from
    /// the triangle's screen-to-texel scale (constant per triangle).
    fn texture_taps(
        &self,
        t: &TexturedSurface,
        buf: &RasterBuffers,
        proj: &Projection,
    ) -> Vec<texture::Taps> {
        let base = t.texture.base();
        let (tw, th) = (base.width as f64, base.height as f64);
        let lod: Vec<f64> = self
            .faces
            .iter()
            .zip(&t.ft)
            .map(|(f, ft)| {
                let s = f.map(|v| proj.uv[v as usize]);
                let q = ft.map(|i| t.vt[i as usize]);
                let (a, b) = (
                    [s[1][0] - s[0][0], s[1][1] - s[0][1]],
                    [s[2][0] - s[0][0], s[2][1] - s[0][1]],
                );
                let det = a[0] * b[1] - a[1] * b[0];
                if det.abs() < 1e-12 {
                    return 0.0;
                }
                // texel-space edges; J = E_tex · E_screen⁻¹, columns ∂tex/∂x and ∂tex/∂y
                let ea = [(q[1][0] - q[0][0]) * tw, (q[1][1] - q[0][1]) * th];
                let eb = [(q[2][0] - q[0][0]) * tw, (q[2][1] - q[0][1]) * th];
                let jx = [
                    (ea[0] * b[1] - eb[0] * a[1]) / det,
                    (ea[1] * b[1] - eb[1] * a[1]) / det,
                ];
                let jy = [
                    (eb[0] * a[0] - ea[0] * b[0]) / det,
                    (eb[1] * a[0] - ea[1] * b[0]) / det,
                ];
                let rho = jx[0].hypot(jx[1]).max(jy[0].hypot(jy[1]));
                rho.max(1e-12).log2()
            })
            .collect();
        (0..buf.len())
            .into_par_iter()
            .map(|p| match buf.face(p) {
                Some(f) => {
                    let b = buf.bary[p];
                    let uv = std::array::from_fn(|d| {
                        (0..3)
                            .map(|k| b[k] as f64 * t.vt[t.ft[f][k] as usize][d])
                            .sum()
                    });
                    t.texture.taps(uv, lod[f])
                }
                None => ([0; 8], [0.0; 8]),
            })
            .collect()
    }

    /// Jacobians of `frame` (rendered from `verts`) as selected by `wrt`.
    pub fn jacobians(
        &self,
        frame: &Frame,
        verts: &[DVec3],
        wrt: Wrt,
    ) -> Result<Jacobians, DrError> {
        let c = frame.image.channels;
        let n = verts.len();
        let grad =
            (wrt.vertices || wrt.camera).then(|| ScreenGradient::new(&frame.image, &frame.buffers));
        let per_vertex = frame.kind == Kind::PerVertex;
        let attr = (wrt.attributes && per_vertex
            || frame.kind == Kind::Depth && (wrt.vertices || wrt.camera))
            .then(|| wrt_attributes(&frame.buffers, &self.faces, c, n, frame.tex.as_deref()));
        let mut out = Jacobians::default();
        if let Some(g) = &grad {
            if wrt.vertices {
                let mut j = g.wrt_vertices(&self.faces, &frame.projection);
                if let (Kind::Depth, Some(a)) = (frame.kind, &attr) {
                    // depth is also an attribute: ∂f/∂A · ∂z/∂V
                    let dz: Vec<_> = (0..n)
                        .flat_map(|v| {
                            (0..3).map(move |d| (v, 3 * v + d, frame.projection.dz_dp[v][d]))
                        })
                        .collect();
                    j = j.add(&a.matmul(&Csr::from_triplets(n, 3 * n, &dz)?)?)?;
                }
                out.vertices = Some(j);
            }
            if wrt.camera {
                let cj = frame.camera.param_jacobian(verts);
                let mut j = g.wrt_camera(&self.faces, &cj);
                if let (Kind::Depth, Some(a)) = (frame.kind, &attr) {
                    let dz: Vec<f64> = cj.iter().flat_map(|r| r[2]).collect();
                    j = j.add(&a.matmul(&Csr::from_dense(n, dz.len() / n.max(1), &dz)?)?)?;
                }
                out.camera = Some(j);
            }
        }
        if wrt.attributes && per_vertex {
            out.attributes = attr;
        }
        if wrt.texture {
            out.texture = self.texture_jacobian(frame)?;
        }
        Ok(out)
    }

    /// `∂f/∂texture` of a textured colour frame: tap weight × `Σ b A`, pushed through the mip
    /// chain onto the base texels. `None` for untextured frames.
    fn texture_jacobian(&self, frame: &Frame) -> Result<Option<Csr>, DrError> {
        let (Some(t), Kind::PerVertex, Some(_)) = (&self.texture, frame.kind, &frame.tex) else {
            return Ok(None);
        };
        let c = frame.image.channels;
        let mut trip = Vec::new();
        for (p, (idx, wts)) in frame.taps.iter().enumerate() {
            if frame.buffers.tri_id[p] == 0 {
                continue;
            }
            for ch in 0..c {
                let a = frame.interp[p * c + ch];
                trip.extend(
                    idx.iter()
                        .zip(wts)
                        .filter(|(_, &w)| w != 0.0)
                        .map(|(&i, &w)| (p * c + ch, i * c + ch, w * a)),
                );
            }
        }
        let all = Csr::from_triplets(
            frame.buffers.len() * c,
            t.texture.num_texels_all_levels() * c,
            &trip,
        )?;
        Ok(Some(all.matmul(&t.texture.mip_operator()?)?))
    }
}

/// 1 on occlusion-boundary pixels, 0 elsewhere (1 channel, not differentiable).
pub fn boundary_image(buf: &RasterBuffers) -> Image {
    Image {
        width: buf.width as usize,
        height: buf.height as usize,
        channels: 1,
        data: buf.boundary.iter().map(|&b| b as f64).collect(),
    }
}
