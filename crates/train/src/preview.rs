//! A small CPU z-buffer rasteriser for report figures: orthographic views of a mesh, flat-shaded.

use glam::DVec3;

/// An RGB8 image.
pub struct Image {
    pub width: usize,
    pub height: usize,
    pub rgb: Vec<u8>,
}

impl Image {
    /// A white image.
    pub fn new(width: usize, height: usize) -> Image {
        Image {
            width,
            height,
            rgb: vec![255; width * height * 3],
        }
    }

    /// Copies `panel` into this image with its top-left corner at (x, y).
    pub fn paste(&mut self, panel: &Image, x: usize, y: usize) {
        for row in 0..panel.height.min(self.height.saturating_sub(y)) {
            let w = panel.width.min(self.width.saturating_sub(x));
            let dst = ((y + row) * self.width + x) * 3;
            self.rgb[dst..dst + 3 * w]
                .copy_from_slice(&panel.rgb[row * panel.width * 3..][..3 * w]);
        }
    }
}

/// Which side the orthographic camera looks from (y is up in both).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum View {
    /// From +z: the body's front, its left (+x) on the image's right.
    Front,
    /// From −z: the body's back.
    Back,
}

/// Renders triangles `faces` of `vertices` into a `size`² image; the square `[cx ± half] × [cy ± half]`
/// (metres, x and y) fills the image. Faces get `color(face)` shaded by their normal's view component.
pub fn render(
    vertices: &[DVec3],
    faces: &[[u32; 3]],
    color: &dyn Fn(usize) -> [f64; 3],
    view: View,
    (cx, cy, half): (f64, f64, f64),
    size: usize,
) -> Image {
    let flip = if view == View::Front { 1.0 } else { -1.0 };
    let scale = size as f64 / (2.0 * half);
    let project = |p: DVec3| {
        [
            ((flip * (p[0] - cx)) + half) * scale,
            (half - (p[1] - cy)) * scale,
            flip * p[2],
        ]
    };
    let mut image = Image::new(size, size);
    let mut depth = vec![f64::NEG_INFINITY; size * size];
    for (f, tri) in faces.iter().enumerate() {
        let [a, b, c] = tri.map(|i| project(vertices[i as usize]));
        // Signed area in image space (y down): positive for triangles facing the camera.
        let area = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
        if area >= 0.0 {
            continue;
        }
        let e1 = [0, 1, 2].map(|k| vertices[tri[1] as usize][k] - vertices[tri[0] as usize][k]);
        let e2 = [0, 1, 2].map(|k| vertices[tri[2] as usize][k] - vertices[tri[0] as usize][k]);
        let n = [
            e1[1] * e2[2] - e1[2] * e2[1],
            e1[2] * e2[0] - e1[0] * e2[2],
            e1[0] * e2[1] - e1[1] * e2[0],
        ];
        let shade = 0.25
            + 0.75
                * (flip * n[2] / (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt()).clamp(0.0, 1.0);
        let rgb = color(f).map(|c| (c * shade * 255.0).round().clamp(0.0, 255.0) as u8);
        let x0 = a[0].min(b[0]).min(c[0]).floor().max(0.0) as usize;
        let x1 = (a[0].max(b[0]).max(c[0]).ceil() as usize).min(size);
        let y0 = a[1].min(b[1]).min(c[1]).floor().max(0.0) as usize;
        let y1 = (a[1].max(b[1]).max(c[1]).ceil() as usize).min(size);
        for y in y0..y1 {
            for x in x0..x1 {
                let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
                let w0 = ((b[0] - px) * (c[1] - py) - (b[1] - py) * (c[0] - px)) / area;
                let w1 = ((c[0] - px) * (a[1] - py) - (c[1] - py) * (a[0] - px)) / area;
                let w2 = 1.0 - w0 - w1;
                if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 {
                    continue;
                }
                let z = w0 * a[2] + w1 * b[2] + w2 * c[2];
                let i = y * size + x;
                if z > depth[i] {
                    depth[i] = z;
                    image.rgb[3 * i..3 * i + 3].copy_from_slice(&rgb);
                }
            }
        }
    }
    image
}

/// A distinct colour per index (golden-angle hues).
pub fn palette(i: usize) -> [f64; 3] {
    let h = (i as f64 * 0.618_033_988_75).fract() * 6.0;
    let x = 1.0 - (h % 2.0 - 1.0).abs();
    let (r, g, b) = match h as usize {
        0 => (1.0, x, 0.0),
        1 => (x, 1.0, 0.0),
        2 => (0.0, 1.0, x),
        3 => (0.0, x, 1.0),
        4 => (x, 0.0, 1.0),
        _ => (1.0, 0.0, x),
    };
    [0.25 + 0.75 * r, 0.25 + 0.75 * g, 0.25 + 0.75 * b]
}
