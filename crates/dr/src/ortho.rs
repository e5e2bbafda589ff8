//! Orthographic views for previews and report figures: a camera looking along `−forward` with
//! `up` vertical, whose triangles go through the CPU rasteriser ([`CpuRasterizer`]) and come
//! out Lambert-shaded (light from the viewer, both sides lit) over a background.

use glam::{DVec3, Vec3};

use crate::image::Image;
use crate::normals::vertex_normals;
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
    right: DVec3,
    up: DVec3,
    forward: DVec3,
    /// The point drawn at the image centre (metres).
    pub centre: DVec3,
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
        forward: DVec3,
        up: DVec3,
        centre: DVec3,
        scale: f64,
        (width, height): (u32, u32),
    ) -> Result<Self, DrError> {
        crate::raster::check_image_size(width, height)?;
        let invalid = |detail: String| DrError::invalid("orthographic camera", detail);
        let unit = |v: DVec3| {
            let n = v.length();
            (n.is_finite() && n > 1e-12).then(|| v / n)
        };
        let forward = unit(forward)
            .ok_or_else(|| invalid(format!("forward {forward:?} is not a direction")))?;
        let right = unit(up.cross(forward)).ok_or_else(|| {
            invalid(format!(
                "up {up:?} is zero, not finite or parallel to forward {forward:?}"
            ))
        })?;
        if !(centre.is_finite() && scale.is_finite() && scale > 0.0) {
            return Err(invalid(format!(
                "centre {centre:?} and scale {scale} must be finite, scale positive"
            )));
        }
        Ok(OrthoCamera {
            right,
            up: forward.cross(right),
            forward,
            centre,
            scale,
            width,
            height,
        })
    }

    /// Unit axes right, up and forward (towards the viewer), orthonormal and right-handed.
    pub fn axes(&self) -> [DVec3; 3] {
        [self.right, self.up, self.forward]
    }

    /// Pixel coordinates `(u, v)` of `p` (the rasteriser's convention: pixel (i, j) centred at
    /// (i, j), v down) and its height towards the viewer (metres).
    pub fn project(&self, p: DVec3) -> DVec3 {
        let d = p - self.centre;
        DVec3::new(
            0.5 * (self.width as f64 - 1.0) + self.scale * d.dot(self.right),
            0.5 * (self.height as f64 - 1.0) - self.scale * d.dot(self.up),
            d.dot(self.forward),
        )
    }

    /// Draws triangles `faces` of `vertices` over `background`: each pixel the nearest face's
    /// `color(face, barycentrics)` times its brightness, from the vertex normals interpolated
    /// there. Errors on bad faces or non-finite vertices.
    pub fn draw(
        &self,
        vertices: &[DVec3],
        faces: &[[u32; 3]],
        color: &dyn Fn(usize, [f64; 3]) -> [f64; 3],
        background: [f64; 3],
    ) -> Result<Drawing, DrError> {
        let normals = vertex_normals(vertices, faces)?.normals;
        let projected: Vec<DVec3> = vertices.iter().map(|&p| self.project(p)).collect();
        let heights = faces.iter().flatten().map(|&v| projected[v as usize].z);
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
        let pix: Vec<Vec3> = (projected.iter())
            .map(|q| Vec3::new(q.x as f32, q.y as f32, (eye - q.z) as f32))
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
            let n: DVec3 = (0..3).map(|c| b[c] * normals[faces[f][c] as usize]).sum();
            let facing = n.dot(self.forward).abs() / n.length().max(1e-12);
            let shade = AMBIENT + DIFFUSE * facing.min(1.0);
            let w = self.width as usize;
            image.put(p % w, p / w, color(f, b).map(|c| c * shade));
            *height = eye - buffers.depth[p] as f64;
        }
        Ok(Drawing { image, heights })
    }
}
