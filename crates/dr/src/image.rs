//! The workspace's one image type: a flat `f64` buffer (what the renderers produce and the
//! image operators consume), its PNG encodings, and the few drawing primitives report figures
//! and previews need (pixels, lines, discs and rings, 8×8 text, pasted panels).
//!
//! Drawing uses the rasteriser's pixel convention ([`crate::raster`]): pixel (i, j), column i
//! and row j down, is centred at (u, v) = (i, j). Everything drawn is clipped to the image.

use std::path::Path;

use crate::DrError;

/// A row-major `height × width × channels` image (channel fastest), values in `[0, 1]` for
/// colour, metres for depth.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Channels per pixel (1 or 3).
    pub channels: usize,
    /// `height * width * channels` values.
    pub data: Vec<f64>,
}

impl Image {
    /// An image filled with `value`.
    pub fn filled(width: usize, height: usize, channels: usize, value: f64) -> Self {
        Image {
            width,
            height,
            channels,
            data: vec![value; width * height * channels],
        }
    }

    /// An RGB image filled with `color`.
    pub fn rgb(width: usize, height: usize, color: [f64; 3]) -> Self {
        Image {
            width,
            height,
            channels: 3,
            data: color.repeat(width * height),
        }
    }

    /// Wraps `data`, checking its length.
    pub fn from_data(
        width: usize,
        height: usize,
        channels: usize,
        data: Vec<f64>,
    ) -> Result<Self, DrError> {
        if width == 0 || height == 0 || channels == 0 {
            return Err(DrError::invalid(
                "image",
                format!("empty size {width}x{height}x{channels}"),
            ));
        }
        if data.len() != width * height * channels {
            return Err(DrError::invalid(
                "image",
                format!(
                    "{width}x{height}x{channels} needs {} values, found {}",
                    width * height * channels,
                    data.len()
                ),
            ));
        }
        Ok(Image {
            width,
            height,
            channels,
            data,
        })
    }

    /// Flat index of `(x, y, c)`.
    pub fn index(&self, x: usize, y: usize, c: usize) -> usize {
        (y * self.width + x) * self.channels + c
    }

    /// The colour of pixel `(x, y)` (a grey image's value in all three).
    pub fn pixel(&self, x: usize, y: usize) -> [f64; 3] {
        std::array::from_fn(|c| self.data[self.index(x, y, c.min(self.channels - 1))])
    }

    /// Sets pixel `(x, y)` to `color` (a grey image to its first value); nothing outside the
    /// image.
    pub fn put(&mut self, x: usize, y: usize, color: [f64; 3]) {
        if x < self.width && y < self.height {
            let i = self.index(x, y, 0);
            for (v, c) in self.data[i..i + self.channels].iter_mut().zip(color) {
                *v = c;
            }
        }
    }

    /// Per-pixel `|self − other|`, e.g. for the Fig 4-4 difference panels.
    pub fn abs_diff(&self, other: &Image) -> Image {
        let data = self
            .data
            .iter()
            .zip(&other.data)
            .map(|(a, b)| (a - b).abs())
            .collect();
        Image {
            data,
            ..self.clone()
        }
    }

    /// Copies `src` into this image with its top-left corner at `(x0, y0)`, clipped; a grey
    /// source pasted into an RGB image becomes RGB.
    pub fn paste(&mut self, src: &Image, x0: usize, y0: usize) {
        for y in 0..src.height.min(self.height.saturating_sub(y0)) {
            for x in 0..src.width.min(self.width.saturating_sub(x0)) {
                self.put(x0 + x, y0 + y, src.pixel(x, y));
            }
        }
    }

    /// A straight segment from `a` to `b` (pixel coordinates), one pixel wide: the pixels
    /// nearest to points every half pixel along it.
    pub fn line(&mut self, a: [f64; 2], b: [f64; 2], color: [f64; 3]) {
        let steps = (2.0 * (b[0] - a[0]).abs().max((b[1] - a[1]).abs()))
            .ceil()
            .max(1.0) as usize;
        for s in 0..=steps {
            let t = s as f64 / steps as f64;
            let (x, y) = (a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]));
            if x > -0.5 && y > -0.5 {
                self.put(x.round() as usize, y.round() as usize, color);
            }
        }
    }

    /// A ring (a disc when `inner` is 0) about `centre`: the pixels whose centre lies between
    /// `inner` and `outer` of it and for which `shown(x, y)` holds (e.g. not hidden by a mesh).
    pub fn ring(
        &mut self,
        centre: [f64; 2],
        (inner, outer): (f64, f64),
        color: [f64; 3],
        shown: impl Fn(usize, usize) -> bool,
    ) {
        let span = |c: f64, n: usize| {
            let lo = (c - outer).ceil().max(0.0);
            let hi = (c + outer).floor().min(n as f64 - 1.0);
            lo as usize..(hi + 1.0).max(lo) as usize
        };
        for y in span(centre[1], self.height) {
            for x in span(centre[0], self.width) {
                let d = (x as f64 - centre[0]).hypot(y as f64 - centre[1]);
                if d >= inner && d <= outer && shown(x, y) {
                    self.put(x, y, color);
                }
            }
        }
    }

    /// Writes ASCII `text` (other characters as `?`) in the public-domain 8×8 font, each glyph
    /// pixel a `scale`×`scale` square, top-left corner at pixel `(x, y)`, clipped at column
    /// `right`; returns the column after the last glyph.
    pub fn text(
        &mut self,
        (x, y): (usize, usize),
        text: &str,
        scale: usize,
        color: [f64; 3],
        right: usize,
    ) -> usize {
        let mut gx = x;
        for c in text.chars() {
            let glyph = font8x8::legacy::BASIC_LEGACY[if c.is_ascii() { c as usize } else { 63 }];
            for (row, bits) in glyph.iter().enumerate() {
                // Bit 0 is the glyph's leftmost column.
                for col in (0..8).filter(|col| bits & (1 << col) != 0) {
                    for (dy, dx) in (0..scale).flat_map(|dy| (0..scale).map(move |dx| (dy, dx))) {
                        let px = gx + col * scale + dx;
                        if px < right {
                            self.put(px, y + row * scale + dy, color);
                        }
                    }
                }
            }
            gx += 8 * scale;
        }
        gx
    }

    /// The bytes of an 8-bit PNG (values clamped to `[0, 1]`).
    pub fn encode_png(&self) -> Result<Vec<u8>, DrError> {
        let bytes: Vec<u8> = self
            .data
            .iter()
            .map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8)
            .collect();
        let color = match self.channels {
            1 => ::image::ExtendedColorType::L8,
            3 => ::image::ExtendedColorType::Rgb8,
            c => {
                return Err(DrError::invalid(
                    "png",
                    format!("cannot write {c} channels"),
                ))
            }
        };
        encode_png(&bytes, self.width as u32, self.height as u32, color)
    }

    /// Writes [`Image::encode_png`]'s bytes to `path` atomically (bodykit-io's writer).
    pub fn save_png(&self, path: &Path) -> Result<(), DrError> {
        Ok(bodykit_io::atomic::write_bytes(path, &self.encode_png()?)?)
    }

    /// The bytes of a 16-bit greyscale PNG of a 1-channel depth image in millimetres (Kinect
    /// convention; 0 = no data for non-finite or non-positive depth).
    pub fn encode_depth_png_mm(&self) -> Result<Vec<u8>, DrError> {
        if self.channels != 1 {
            return Err(DrError::invalid(
                "depth png",
                format!("needs 1 channel, found {}", self.channels),
            ));
        }
        let bytes: Vec<u8> = self
            .data
            .iter()
            .map(|&d| {
                if d.is_finite() && d > 0.0 {
                    (d * 1000.0).round().min(65535.0) as u16
                } else {
                    0
                }
            })
            .flat_map(u16::to_ne_bytes)
            .collect();
        encode_png(
            &bytes,
            self.width as u32,
            self.height as u32,
            ::image::ExtendedColorType::L16,
        )
    }
}

/// PNG file bytes of `w × h` pixels `bytes` of type `color`.
fn encode_png(
    bytes: &[u8],
    w: u32,
    h: u32,
    color: ::image::ExtendedColorType,
) -> Result<Vec<u8>, DrError> {
    use ::image::ImageEncoder;
    let mut out = Vec::new();
    ::image::codecs::png::PngEncoder::new(&mut out)
        .write_image(bytes, w, h, color)
        .map_err(|e| DrError::invalid("png", e.to_string()))?;
    Ok(out)
}
