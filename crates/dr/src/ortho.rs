//! Orthographic views for previews and report figures: a camera looking along `−forward` with
//! `up` vertical, whose triangles go through the CPU rasteriser ([`CpuRasterizer`]) and come
//! out Lambert-shaded (light from the viewer, both sides lit) over a background.

use crate::image::Image;
use crate::normals::{cross, dot, vertex_normals};
use crate::raster::{CpuRasterizer, RasterInput, Rasterizer};
use crate::DrError;

/// Brightness of a surface seen edge-on.
const AMBIENT: f64 = 0.25;
/// Brightness added on a surface facing the viewer: a white surface stays darker than a white
/// background.
const DIFFUSE: f64 = 0.7;
/// The rasteriser's depth is measured from an eye this many times the mesh's depth extent in
/// front of it, so its perspective-correct barycentrics are affine to within about 1e-3.
const EYE_DISTANCE: f64 = 1e3;

/// An orthographic camera: pixels are `scale` per metre along `right` (columns) and `up` (rows,
/// drawn upwards), `centre` is drawn at the image centre, and "height" is the distance towards
/// the viewer along `forward` from the plane through `centre`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OrthoCamera {
    right: [f64; 3],
    up: [f64; 3],
    forward: [f64; 3],
    /// The point drawn at the image centre (metres).
    pub centre: [f64; 3],
    /// Pixels per metre.
    pub scale: f64,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
}

/// What an [`OrthoCamera`] drew: the shaded image and, per pixel (row-major), the height of the
/// visible surface (`−∞` on background), e.g. to tell which markers the mesh hides.
#[derive(Clone, Debug)]
pub struct Drawing {
    /// The shaded mesh over the background (RGB).
    pub image: Image,
    /// Height towards the viewer of the visible surface, as [`OrthoCamera::project`]'s third
    /// coordinate.
    pub heights: Vec<f64>,
}

impl OrthoCamera {
    /// The camera looking along `−forward`, with the part of `up` orthogonal to it vertical.
    /// Errors unless `forward` and `up` are finite, non-zero and not parallel, `centre` is
    /// finite, `scale` finite and positive, and the size one the rasteriser accepts.
    pub fn new(
        forward: [f64; 3],
        up: [f64; 3],
        centre: [f64; 3],
        scale: f64,
        (width, height): (u32, u32),
    ) -> Result<Self, DrError> {
        crate::raster::check_image_size(width, height)?;
        let invalid = |detail: String| DrError::invalid("orthographic camera", detail);
        let unit = |v: [f64; 3]| {
            let n = dot(v, v).sqrt();
            (n.is_finite() && n > 1e-12).then(|| v.map(|c| c / n))
        };
        let forward = unit(forward)
            .ok_or_else(|| invalid(format!("forward {forward:?} is not a direction")))?;
        let right = unit(cross(up, forward)).ok_or_else(|| {
            invalid(format!(
                "up {up:?} is zero, not finite or parallel to forward {forward:?}"
            ))
        })?;
        if !(centre.iter().all(|c| c.is_finite()) && scale.is_finite() && scale > 0.0) {
            return Err(invalid(format!(
                "centre {centre:?} and scale {scale} must be finite, scale positive"
            )));
        }
        Ok(OrthoCamera {
            right,
            up: cross(forward, right),
            forward,
            centre,
            scale,
            width,
            height,
        })
    }

    /// Unit axes right, up and forward (towards the viewer), orthonormal and right-handed.
    pub fn axes(&self) -> [[f64; 3]; 3] {
        [self.right, self.up, self.forward]
    }

    /// Pixel coordinates `(u, v)` of `p` (the rasteriser's convention: pixel (i, j) centred at
    /// (i, j), v down) and its height towards the viewer (metres).
    pub fn project(&self, p: [f64; 3]) -> [f64; 3] {
        let d = [0, 1, 2].map(|k| p[k] - self.centre[k]);
        [
            0.5 * (self.width as f64 - 1.0) + self.scale * dot(d, self.right),
            0.5 * (self.height as f64 - 1.0) - self.scale * dot(d, self.up),
            dot(d, self.forward),
        ]
    }

    /// Draws triangles `faces` of `vertices` over `background`: each pixel the nearest face's
    /// `color(face, barycentrics)` times its brightness, from the vertex normals interpolated
    /// there. Errors on bad faces or non-finite vertices.
    pub fn draw(
        &self,
        vertices: &[[f64; 3]],
        faces: &[[u32; 3]],
        color: &dyn Fn(usize, [f64; 3]) -> [f64; 3],
        background: [f64; 3],
    ) -> Result<Drawing, DrError> {
        let normals = vertex_normals(vertices, faces)?.normals;
        let projected: Vec<[f64; 3]> = vertices.iter().map(|&p| self.project(p)).collect();
        let heights = faces.iter().flatten().map(|&v| projected[v as usize][2]);
        let (lo, hi) = heights.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), h| {
            (lo.min(h), hi.max(h))
        });
        // Depth = eye − height: every used vertex at least EYE_DISTANCE × extent in front (any
        // eye without faces).
        let eye = if lo <= hi {
            hi + EYE_DISTANCE * (hi - lo).max(1e-3)
        } else {
            1.0
        };
        let pix: Vec<[f32; 3]> = (projected.iter())
            .map(|q| [q[0] as f32, q[1] as f32, (eye - q[2]) as f32])
            .collect();
        let buffers = CpuRasterizer::default().rasterize(&RasterInput {
            verts: &pix,
            faces,
            width: self.width,
            height: self.height,
        })?;
        let mut image = Image::rgb(self.width as usize, self.height as usize, background);
        let mut heights = vec![f64::NEG_INFINITY; buffers.len()];
        for (p, height) in heights.iter_mut().enumerate() {
            let Some(f) = buffers.face(p) else { continue };
            let b = buffers.bary[p].map(f64::from);
            let n: [f64; 3] = std::array::from_fn(|k| {
                (0..3)
                    .map(|c| b[c] * normals[faces[f][c] as usize][k])
                    .sum()
            });
            let facing = dot(n, self.forward).abs() / dot(n, n).sqrt().max(1e-12);
            let shade = AMBIENT + DIFFUSE * facing.min(1.0);
            let w = self.width as usize;
            image.put(p % w, p / w, color(f, b).map(|c| c * shade));
            *height = eye - buffers.depth[p] as f64;
        }
        Ok(Drawing { image, heights })
    }
}
