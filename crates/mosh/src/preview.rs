//! Small CPU previews for checking MoSh by eye: meshes drawn orthographically with a z-buffer
//! and Lambert shading, markers on top (observed as filled green balls, simulated as red rings
//! around them, as in Fig 3-10), side-by-side panels each framed around its own body under a
//! caption, and a legend.

use std::ops::Range;
use std::path::Path;

use glam::DVec3;

use crate::MoshError;
use bodykit_io::atomic::write_bytes;

/// Observed-marker colour.
pub const GREEN: [u8; 3] = [40, 200, 60];
/// Simulated-marker colour.
pub const RED: [u8; 3] = [220, 40, 40];
/// Colour of everything not drawn.
pub const BACKGROUND: [u8; 3] = [255; 3];
/// Caption and legend text colour.
const INK: [u8; 3] = [20; 3];
/// Markers hidden by the mesh by more than this (metres in depth) are not drawn.
const HIDDEN_BY: f64 = 0.02;

/// How a marker is drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Mark {
    /// A filled disc.
    Ball,
    /// A ring wider than a ball, drawn after every ball so that a ball under it stays visible.
    Ring,
}

/// A marker to draw: where, in which colour and how.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Marker {
    /// Position (metres, the mesh's frame).
    pub position: DVec3,
    /// RGB colour.
    pub color: [u8; 3],
    /// Ball or ring.
    pub mark: Mark,
}

impl Marker {
    /// An observed marker: a green ball.
    pub fn observed(position: DVec3) -> Self {
        Marker {
            position,
            color: GREEN,
            mark: Mark::Ball,
        }
    }

    /// A simulated marker: a red ring.
    pub fn simulated(position: DVec3) -> Self {
        Marker {
            position,
            color: RED,
            mark: Mark::Ring,
        }
    }
}

/// One panel: a mesh with markers, seen from `forward` (towards the viewer) with `up` vertical,
/// under a caption (lines separated by `\n`; empty for none).
#[derive(Clone, Debug)]
pub struct Panel<'a> {
    /// Mesh vertices (metres).
    pub vertices: Vec<DVec3>,
    /// Mesh triangles.
    pub faces: &'a [[u32; 3]],
    /// Markers drawn over the mesh.
    pub markers: Vec<Marker>,
    /// Direction shown vertical, pointing up.
    pub up: DVec3,
    /// Direction towards the viewer.
    pub forward: DVec3,
    /// Caption text (ASCII).
    pub caption: String,
}

/// Sizes (pixels) of a sheet of panels side by side, with captions above and a legend below.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sheet {
    /// Width of each panel.
    pub panel_width: usize,
    /// Height of each panel's drawing area, below its caption.
    pub body_height: usize,
    /// Free pixels between anything drawn and the edges of its area.
    pub margin: usize,
    /// Radius of a marker ball; rings are wider (see [`Sheet::ring_radii`]).
    pub ball_radius: f64,
    /// Integer scale of the 8×8 font.
    pub text_scale: usize,
}

impl Sheet {
    /// Proportions for drawing areas `height` pixels high (a standing body's aspect).
    pub fn new(height: usize) -> Self {
        Sheet {
            panel_width: height * 3 / 5,
            body_height: height,
            margin: (height / 40).max(4),
            ball_radius: (height as f64 / 160.0).max(2.0),
            text_scale: (height / 350).max(1),
        }
    }

    /// Inner and outer radius of a simulated-marker ring: clear of a ball at the same spot.
    pub fn ring_radii(&self) -> (f64, f64) {
        let thickness = (0.5 * self.ball_radius).max(2.0);
        let inner = self.ball_radius + 0.5;
        (inner, inner + thickness)
    }

    /// Height of a caption strip of `lines` lines (0 without a caption).
    pub fn caption_height(&self, lines: usize) -> usize {
        if lines == 0 {
            0
        } else {
            lines * self.line_height() + self.margin
        }
    }

    /// Height of the legend strip of a sheet with a legend.
    pub fn legend_height(&self) -> usize {
        let (_, ring) = self.ring_radii();
        (2.0 * ring).ceil().max((8 * self.text_scale) as f64) as usize + 2 * self.margin
    }

    /// The panels side by side, each framed around its own mesh and markers at a common scale,
    /// with the legend (each entry a marker style and its name) in a strip below.
    pub fn draw(&self, panels: &[Panel], legend: &[(Marker, &str)]) -> Canvas {
        let lines = panels
            .iter()
            .map(|p| caption_lines(&p.caption).len())
            .max()
            .unwrap_or(0);
        let top = self.caption_height(lines);
        let bottom = if legend.is_empty() {
            0
        } else {
            self.legend_height()
        };
        let mut sheet = Canvas::new(
            self.panel_width * panels.len(),
            top + self.body_height + bottom,
        );
        for (i, (panel, view)) in panels.iter().zip(self.views(panels)).enumerate() {
            let x0 = i * self.panel_width;
            let mut body = Canvas::new(self.panel_width, self.body_height);
            body.mesh(&view, &panel.vertices, panel.faces);
            body.markers(&view, &panel.markers, self);
            sheet.paste(&body, x0, top);
            for (k, line) in caption_lines(&panel.caption).iter().enumerate() {
                let y = self.margin + k * self.line_height();
                sheet.text(
                    x0 + self.margin,
                    y,
                    line,
                    self.text_scale,
                    x0 + self.panel_width,
                );
            }
        }
        self.legend(&mut sheet, top + self.body_height, legend);
        sheet
    }

    /// Vertical distance between caption lines.
    fn line_height(&self) -> usize {
        10 * self.text_scale
    }

    /// Each panel's view: centred on its own mesh and markers, at the largest scale at which
    /// every panel's mesh, markers (with their radius) and margins fit its drawing area.
    fn views(&self, panels: &[Panel]) -> Vec<View> {
        let reach = self.ring_radii().1.ceil() + self.margin as f64;
        let free_w = (self.panel_width as f64 - 2.0 * reach).max(1.0);
        let free_h = (self.body_height as f64 - 2.0 * reach).max(1.0);
        let mut views: Vec<View> = panels
            .iter()
            .map(|p| {
                let points = p
                    .vertices
                    .iter()
                    .chain(p.markers.iter().map(|m| &m.position));
                View::around(points.copied(), p.forward, p.up)
            })
            .collect();
        let scale = views
            .iter()
            .map(|v| (free_w / v.extent.x).min(free_h / v.extent.y))
            .fold(f64::INFINITY, f64::min);
        for v in &mut views {
            v.scale = scale;
        }
        views
    }

    /// Draws the legend entries left to right in the strip starting at row `y0`.
    fn legend(&self, sheet: &mut Canvas, y0: usize, legend: &[(Marker, &str)]) {
        let (_, ring) = self.ring_radii();
        let cy = y0 as f64 + 0.5 * self.legend_height() as f64;
        let text_y = (cy - 4.0 * self.text_scale as f64).round().max(0.0) as usize;
        let mut x = self.margin as f64;
        for (marker, name) in legend {
            let cx = x + ring;
            sheet.mark(cx, cy, 0.0, marker, self);
            x = cx + ring + self.margin as f64 * 0.5;
            let end = sheet.text(x as usize, text_y, name, self.text_scale, sheet.width);
            x = end as f64 + 2.0 * self.margin as f64;
        }
    }
}

/// Panels of one mesh seen from `forward` and from behind, captioned "front" and "back".
pub fn front_back<'a>(
    vertices: &[DVec3],
    faces: &'a [[u32; 3]],
    markers: &[Marker],
    up: DVec3,
    forward: DVec3,
) -> [Panel<'a>; 2] {
    [(forward, "front"), (-forward, "back")].map(|(forward, caption)| Panel {
        vertices: vertices.to_vec(),
        faces,
        markers: markers.to_vec(),
        up,
        forward,
        caption: caption.into(),
    })
}

/// An RGB canvas with a depth buffer.
pub struct Canvas {
    width: usize,
    height: usize,
    rgb: Vec<[u8; 3]>,
    depth: Vec<f64>,
}

/// An orthographic view along `-forward` with `up` vertical, centred on a box of points.
#[derive(Clone, Copy, Debug)]
struct View {
    right: DVec3,
    up: DVec3,
    forward: DVec3,
    /// Centre of the box, in view coordinates (right, up, forward).
    centre: DVec3,
    /// Size of the box in view coordinates (at least a micrometre in right and up).
    extent: DVec3,
    /// Pixels per metre.
    scale: f64,
}

impl View {
    /// The view from `forward` with `up` vertical, centred on `points`, at scale 1.
    fn around(points: impl Iterator<Item = DVec3>, forward: DVec3, up: DVec3) -> Self {
        let forward = forward.normalize();
        let right = up.cross(forward).normalize();
        let up = forward.cross(right);
        let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
        for p in points {
            let q = DVec3::new(p.dot(right), p.dot(up), p.dot(forward));
            lo = lo.min(q);
            hi = hi.max(q);
        }
        if lo.x > hi.x {
            (lo, hi) = (DVec3::ZERO, DVec3::ZERO);
        }
        View {
            right,
            up,
            forward,
            centre: (lo + hi) * 0.5,
            extent: (hi - lo).max(DVec3::splat(1e-6)),
            scale: 1.0,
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
    /// A blank canvas.
    pub fn new(width: usize, height: usize) -> Self {
        Canvas {
            width,
            height,
            rgb: vec![BACKGROUND; width * height],
            depth: vec![f64::NEG_INFINITY; width * height],
        }
    }

    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// The colour at column `x`, row `y`.
    pub fn pixel(&self, x: usize, y: usize) -> [u8; 3] {
        self.rgb[y * self.width + x]
    }

    /// Draws the mesh in grey with Lambert shading (light from the viewer).
    fn mesh(&mut self, view: &View, vertices: &[DVec3], faces: &[[u32; 3]]) {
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
            for y in pixel_span(q.map(|v| v.y), h) {
                for x in pixel_span(q.map(|v| v.x), w) {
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

    /// Draws the markers the mesh does not hide: balls first, then rings over them.
    fn markers(&mut self, view: &View, markers: &[Marker], sheet: &Sheet) {
        for mark in [Mark::Ball, Mark::Ring] {
            for m in markers.iter().filter(|m| m.mark == mark) {
                let q = view.project(m.position, self.width, self.height);
                self.mark(q.x, q.y, q.z, m, sheet);
            }
        }
    }

    /// Draws `marker`'s ball or ring centred at pixel coordinates `(cx, cy)`, at depth `z`,
    /// on the pixels whose centre it covers and where the mesh is not nearer by [`HIDDEN_BY`].
    fn mark(&mut self, cx: f64, cy: f64, z: f64, marker: &Marker, sheet: &Sheet) {
        let (inner, outer) = match marker.mark {
            Mark::Ball => (0.0, sheet.ball_radius),
            Mark::Ring => sheet.ring_radii(),
        };
        for y in pixel_span([cy - outer, cy + outer, cy], self.height) {
            for x in pixel_span([cx - outer, cx + outer, cx], self.width) {
                let d = (x as f64 + 0.5 - cx).hypot(y as f64 + 0.5 - cy);
                let k = y * self.width + x;
                if d >= inner && d <= outer && z + HIDDEN_BY >= self.depth[k] {
                    self.rgb[k] = marker.color;
                }
            }
        }
    }

    /// Writes `text` with its top-left corner at `(x, y)`, glyphs `scale` times 8×8 pixels,
    /// clipped at column `right`; returns the column after the last glyph.
    fn text(&mut self, x: usize, y: usize, text: &str, scale: usize, right: usize) -> usize {
        let right = right.min(self.width);
        let mut gx = x;
        for c in text.chars() {
            let glyph = font8x8::legacy::BASIC_LEGACY[if c.is_ascii() { c as usize } else { 63 }];
            for (row, bits) in glyph.iter().enumerate() {
                for col in (0..8).filter(|col| bits & (1 << col) != 0) {
                    for (dy, dx) in (0..scale).flat_map(|dy| (0..scale).map(move |dx| (dy, dx))) {
                        let (px, py) = (gx + col * scale + dx, y + row * scale + dy);
                        if px < right && py < self.height {
                            self.rgb[py * self.width + px] = INK;
                        }
                    }
                }
            }
            gx += 8 * scale;
        }
        gx
    }

    /// Copies `other` onto this canvas with its top-left corner at `(x0, y0)`, clipped.
    fn paste(&mut self, other: &Canvas, x0: usize, y0: usize) {
        for y in 0..other.height.min(self.height.saturating_sub(y0)) {
            for x in 0..other.width.min(self.width.saturating_sub(x0)) {
                self.rgb[(y0 + y) * self.width + x0 + x] = other.rgb[y * other.width + x];
            }
        }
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
        Ok(write_bytes(path, &bytes)?)
    }
}

/// The non-empty lines of a caption.
fn caption_lines(caption: &str) -> Vec<&str> {
    caption.lines().filter(|l| !l.is_empty()).collect()
}

/// The pixels covering coordinates `c`, clipped to `0..len`.
fn pixel_span(c: [f64; 3], len: usize) -> Range<usize> {
    let lo = c.iter().copied().fold(f64::INFINITY, f64::min).floor();
    let hi = c.iter().copied().fold(f64::NEG_INFINITY, f64::max).ceil();
    lo.max(0.0) as usize..(hi.max(-1.0) as usize + 1).min(len)
}
