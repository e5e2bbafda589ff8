//! Small CPU previews for checking MoSh by eye: meshes drawn orthographically by dr's CPU
//! rasteriser with Lambert shading, markers on top (observed as filled green balls, simulated as
//! red rings around them, as in Fig 3-10), side-by-side panels each framed around its own body
//! under a caption, and a legend.

use bodykit_dr::image::Image;
use bodykit_dr::ortho::{Drawing, OrthoCamera};
use glam::DVec3;

use crate::MoshError;

/// Observed-marker colour.
pub const GREEN: [f64; 3] = [0.16, 0.78, 0.24];
/// Simulated-marker colour.
pub const RED: [f64; 3] = [0.86, 0.16, 0.16];
/// Colour of everything not drawn.
pub const BACKGROUND: [f64; 3] = [1.0; 3];
/// Caption and legend text colour.
const INK: [f64; 3] = [0.08; 3];
/// Colour of the meshes before shading.
const SKIN: [f64; 3] = [1.0; 3];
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
    /// RGB colour (values in `[0, 1]`).
    pub color: [f64; 3],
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

    /// Inner and outer radius of `mark`'s ball or ring.
    pub fn radii(&self, mark: Mark) -> (f64, f64) {
        match mark {
            Mark::Ball => (0.0, self.ball_radius),
            Mark::Ring => self.ring_radii(),
        }
    }

    /// The panels side by side, each framed around its own mesh and markers at a common scale,
    /// with the legend (each entry a marker style and its name) in a strip below. Errors on a
    /// panel whose faces, vertices or view directions cannot be drawn.
    pub fn draw(&self, panels: &[Panel], legend: &[(Marker, &str)]) -> Result<Image, MoshError> {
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
        let mut sheet = Image::rgb(
            self.panel_width * panels.len(),
            top + self.body_height + bottom,
            BACKGROUND,
        );
        for (i, (panel, camera)) in panels.iter().zip(self.cameras(panels)?).enumerate() {
            let x0 = i * self.panel_width;
            let mut body = camera.draw(&panel.vertices, panel.faces, &|_, _| SKIN, BACKGROUND)?;
            self.markers(&mut body, &camera, &panel.markers);
            sheet.paste(&body.image, x0, top);
            for (k, line) in caption_lines(&panel.caption).iter().enumerate() {
                let y = self.margin + k * self.line_height();
                let at = (x0 + self.margin, y);
                sheet.text(at, line, self.text_scale, INK, x0 + self.panel_width);
            }
        }
        self.legend(&mut sheet, top + self.body_height, legend);
        Ok(sheet)
    }

    /// Vertical distance between caption lines.
    fn line_height(&self) -> usize {
        10 * self.text_scale
    }

    /// Each panel's camera: centred on its own mesh and markers, at the largest scale at which
    /// every panel's mesh, markers (with their radius) and margins fit its drawing area.
    fn cameras(&self, panels: &[Panel]) -> Result<Vec<OrthoCamera>, MoshError> {
        let reach = self.ring_radii().1.ceil() + self.margin as f64;
        let free_w = (self.panel_width as f64 - 2.0 * reach).max(1.0);
        let free_h = (self.body_height as f64 - 2.0 * reach).max(1.0);
        let size = (self.panel_width as u32, self.body_height as u32);
        let mut scale = f64::INFINITY;
        let mut cameras = Vec::with_capacity(panels.len());
        for p in panels {
            let mut camera = OrthoCamera::new(p.forward, p.up, DVec3::ZERO, 1.0, size)?;
            let axes = camera.axes();
            // The box of the mesh and markers in view coordinates (right, up, forward).
            let (mut lo, mut hi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
            for q in p
                .vertices
                .iter()
                .chain(p.markers.iter().map(|m| &m.position))
            {
                let v = DVec3::new(q.dot(axes[0]), q.dot(axes[1]), q.dot(axes[2]));
                (lo, hi) = (lo.min(v), hi.max(v));
            }
            if lo.x > hi.x {
                (lo, hi) = (DVec3::ZERO, DVec3::ZERO);
            }
            let (mid, extent) = ((lo + hi) * 0.5, (hi - lo).max(DVec3::splat(1e-6)));
            camera.centre = axes[0] * mid.x + axes[1] * mid.y + axes[2] * mid.z;
            scale = scale.min(free_w / extent.x).min(free_h / extent.y);
            cameras.push(camera);
        }
        for c in &mut cameras {
            c.scale = scale;
        }
        Ok(cameras)
    }

    /// Draws the markers `body`'s mesh does not hide by more than [`HIDDEN_BY`]: balls first,
    /// then rings over them.
    fn markers(&self, body: &mut Drawing, camera: &OrthoCamera, markers: &[Marker]) {
        let w = body.image.width;
        for mark in [Mark::Ball, Mark::Ring] {
            for m in markers.iter().filter(|m| m.mark == mark) {
                let DVec3 {
                    x: u,
                    y: v,
                    z: height,
                } = camera.project(m.position);
                let shown = |x, y| height + HIDDEN_BY >= body.heights[y * w + x];
                body.image.ring([u, v], self.radii(mark), m.color, shown);
            }
        }
    }

    /// Draws the legend entries left to right in the strip starting at row `y0`.
    fn legend(&self, sheet: &mut Image, y0: usize, legend: &[(Marker, &str)]) {
        let (_, ring) = self.ring_radii();
        // Pixel centres: row y0 + k is centred at y0 + k.
        let cy = y0 as f64 + 0.5 * (self.legend_height() as f64 - 1.0);
        let text_y = (cy + 0.5 - 4.0 * self.text_scale as f64).round().max(0.0) as usize;
        let mut x = self.margin as f64;
        for (marker, name) in legend {
            let cx = x + ring - 0.5;
            sheet.ring([cx, cy], self.radii(marker.mark), marker.color, |_, _| true);
            x = cx + 0.5 + ring + self.margin as f64 * 0.5;
            let end = sheet.text(
                (x as usize, text_y),
                name,
                self.text_scale,
                INK,
                sheet.width,
            );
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

/// The non-empty lines of a caption.
fn caption_lines(caption: &str) -> Vec<&str> {
    caption.lines().filter(|l| !l.is_empty()).collect()
}
