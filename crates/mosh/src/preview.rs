//! Small CPU previews for checking MoSh by eye: a mesh drawn orthographically with a z-buffer
//! and Lambert shading, with coloured marker balls on top (marker placement front/back;
//! observed green vs simulated red as in Fig 3-10).

use std::path::Path;

use glam::DVec3;

use crate::output::write_atomic;
use crate::MoshError;

/// Marker colours.
pub const GREEN: [u8; 3] = [40, 200, 60];
/// Simulated-marker colour.
pub const RED: [u8; 3] = [220, 40, 40];

/// An RGB canvas with a depth buffer.
pub struct Canvas {
    width: usize,
    height: usize,
    rgb: Vec<[u8; 3]>,
    depth: Vec<f64>,
}

/// An orthographic view: looking along `-forward` with `up` vertical, fitted to a box.
#[derive(Clone, Copy, Debug)]
pub struct View {
    right: DVec3,
    up: DVec3,
    forward: DVec3,
    centre: DVec3,
    scale: f64,
}

impl View {
    /// A view of the points `fit` from direction `forward` (towards the viewer), `up` vertical,
    /// on a `size`-pixel-high canvas.
    pub fn fitted(fit: &[DVec3], forward: DVec3, up: DVec3, size: usize) -> Self {
        let forward = forward.normalize();
        let right = up.cross(forward).normalize();
        let up = forward.cross(right);
        let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
        for p in fit {
            let q = DVec3::new(p.dot(right), p.dot(up), p.dot(forward));
            lo = lo.min(q);
            hi = hi.max(q);
        }
        let extent = (hi - lo).max_element().max(1e-6);
        View {
            right,
            up,
            forward,
            centre: (lo + hi) * 0.5,
            scale: 0.92 * size as f64 / extent,
        }
    }

    /// Pixel coordinates and depth (larger = nearer) of `p` on a `w×h` canvas.
    fn project(&self, p: DVec3, w: usize, h: usize) -> DVec3 {
        let q = DVec3::new(p.dot(self.right), p.dot(self.up), p.dot(self.forward)) - self.centre;
        DVec3::new(
            w as f64 * 0.5 + q.x * self.scale,
            h as f64 * 0.5 - q.y * self.scale,
            q.z,
        )
    }
}

impl Canvas {
    /// A white canvas.
    pub fn new(width: usize, height: usize) -> Self {
        Canvas {
            width,
            height,
            rgb: vec![[255; 3]; width * height],
            depth: vec![f64::NEG_INFINITY; width * height],
        }
    }

    /// Draws the mesh in grey with Lambert shading (light from the viewer).
    pub fn mesh(&mut self, view: &View, vertices: &[DVec3], faces: &[[u32; 3]]) {
        let (w, h) = (self.width, self.height);
        for f in faces {
            let p = f.map(|v| vertices[v as usize]);
            let n = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero();
            let shade = 0.25 + 0.7 * n.dot(view.forward).abs();
            let q = p.map(|x| view.project(x, w, h));
            let area =
                (q[1].x - q[0].x) * (q[2].y - q[0].y) - (q[2].x - q[0].x) * (q[1].y - q[0].y);
            if area.abs() < 1e-12 {
                continue;
            }
            let (x0, x1) = pixel_span(q.map(|v| v.x), w);
            let (y0, y1) = pixel_span(q.map(|v| v.y), h);
            for y in y0..=y1 {
                for x in x0..=x1 {
                    let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
                    let b1 = ((px - q[0].x) * (q[2].y - q[0].y)
                        - (q[2].x - q[0].x) * (py - q[0].y))
                        / area;
                    let b2 = ((q[1].x - q[0].x) * (py - q[0].y)
                        - (px - q[0].x) * (q[1].y - q[0].y))
                        / area;
                    let b0 = 1.0 - b1 - b2;
                    if b0 < 0.0 || b1 < 0.0 || b2 < 0.0 {
                        continue;
                    }
                    let z = b0 * q[0].z + b1 * q[1].z + b2 * q[2].z;
                    let k = y * w + x;
                    if z > self.depth[k] {
                        self.depth[k] = z;
                        let g = (255.0 * shade).clamp(0.0, 255.0) as u8;
                        self.rgb[k] = [g, g, g];
                    }
                }
            }
        }
    }

    /// Draws a ball of `radius` pixels at `p` unless the mesh hides it by more than `tolerance`
    /// (metres in depth).
    pub fn ball(&mut self, view: &View, p: DVec3, radius: f64, color: [u8; 3], tolerance: f64) {
        let (w, h) = (self.width, self.height);
        let q = view.project(p, w, h);
        let r = radius.ceil() as i64;
        for dy in -r..=r {
            for dx in -r..=r {
                let (x, y) = (q.x as i64 + dx, q.y as i64 + dy);
                if x < 0
                    || y < 0
                    || x >= w as i64
                    || y >= h as i64
                    || (dx * dx + dy * dy) as f64 > radius * radius
                {
                    continue;
                }
                let k = y as usize * w + x as usize;
                if q.z + tolerance >= self.depth[k] {
                    self.rgb[k] = color;
                }
            }
        }
    }

    /// Places `other` to the right of this canvas.
    pub fn beside(self, other: Canvas) -> Canvas {
        let height = self.height.max(other.height);
        let width = self.width + other.width;
        let mut out = Canvas::new(width, height);
        for (src, x0) in [(&self, 0), (&other, self.width)] {
            for y in 0..src.height {
                for x in 0..src.width {
                    out.rgb[y * width + x0 + x] = src.rgb[y * src.width + x];
                }
            }
        }
        out
    }

    /// Writes the canvas as PNG, atomically.
    pub fn save_png(&self, path: &Path) -> Result<(), MoshError> {
        let raw: Vec<u8> = self.rgb.iter().flatten().copied().collect();
        let img = image::RgbImage::from_raw(self.width as u32, self.height as u32, raw)
            .ok_or_else(|| MoshError::Input("preview: canvas size mismatch".into()))?;
        let mut bytes = Vec::new();
        img.write_to(
            &mut std::io::Cursor::new(&mut bytes),
            image::ImageFormat::Png,
        )
        .map_err(|e| MoshError::Io {
            path: path.display().to_string(),
            source: std::io::Error::other(e),
        })?;
        write_atomic(path, &bytes)
    }
}

/// One view of a mesh with balls at `markers` (each with its colour), seen from `forward`.
pub fn view(
    vertices: &[DVec3],
    faces: &[[u32; 3]],
    markers: &[(DVec3, [u8; 3])],
    up: DVec3,
    forward: DVec3,
    size: usize,
) -> Canvas {
    let view = View::fitted(vertices, forward, up, size);
    let mut c = Canvas::new(size * 3 / 5, size);
    c.mesh(&view, vertices, faces);
    for &(p, col) in markers {
        c.ball(&view, p, size as f64 / 160.0, col, 0.02);
    }
    c
}

/// Front and back views side by side.
pub fn front_back(
    vertices: &[DVec3],
    faces: &[[u32; 3]],
    markers: &[(DVec3, [u8; 3])],
    up: DVec3,
    forward: DVec3,
    size: usize,
) -> Canvas {
    view(vertices, faces, markers, up, forward, size)
        .beside(view(vertices, faces, markers, up, -forward, size))
}

/// The pixel range `lo..=hi` covering coordinates `c`, clipped to `0..len`.
fn pixel_span(c: [f64; 3], len: usize) -> (usize, usize) {
    let lo = c
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min)
        .floor()
        .max(0.0) as usize;
    let hi = c.iter().copied().fold(f64::NEG_INFINITY, f64::max).ceil() as usize;
    (lo, hi.min(len.saturating_sub(1)))
}
