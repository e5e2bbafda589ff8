//! The observations of a capture: per view a colour image (8-bit RGB PNG, values in `[0, 1]`) and
//! a depth image (16-bit greyscale PNG in millimetres, 0 = no data, held in metres), plus the
//! background depth shot; checked against the cameras on construction. Also the person mask
//! (depth in front of the background) and the half-resolution copies of the coarse-to-fine fit.

use std::path::Path;

use bodykit_dr::camera::Camera;
use bodykit_dr::camera::RgbdCameras;
use bodykit_dr::image::Image;

use crate::error::RgbdError;

/// Depth closer than the background by more than `PERSON_MARGIN + PERSON_MARGIN_PER_M2 · z²`
/// is the person (metres; the second part is ≈ 5σ of Kinect-like noise on both shots).
pub const PERSON_MARGIN: f64 = 0.05;
/// Depth-dependent part of the person margin (per m² of background depth).
pub const PERSON_MARGIN_PER_M2: f64 = 0.012;
/// Fewer person pixels than this fraction of the image means nobody is in view.
pub const MIN_PERSON_FRACTION: f64 = 0.002;

/// A validated capture: `n` views of colour and depth, a background depth image, the cameras.
#[derive(Clone, Debug)]
pub struct Capture {
    /// Colour images (3 channels), colour-camera size.
    pub color: Vec<Image>,
    /// Depth images (1 channel, metres, 0 = no data), depth-camera size.
    pub depth: Vec<Image>,
    /// Depth of the empty scene (metres, 0 = no data).
    pub background: Image,
    /// The depth and colour cameras.
    pub cameras: RgbdCameras,
}

impl Capture {
    /// Checks view counts, channels, sizes against the cameras and that every view shows a
    /// person; `names` label the images in errors (colour views, depth views, background).
    pub fn new(
        color: Vec<Image>,
        depth: Vec<Image>,
        background: Image,
        cameras: RgbdCameras,
        names: &Names,
    ) -> Result<Self, RgbdError> {
        if color.len() != depth.len() || color.is_empty() {
            return Err(RgbdError::invalid(
                "views",
                format!(
                    "expected as many colour as depth images (at least one), found {} colour and {} depth",
                    color.len(),
                    depth.len()
                ),
            ));
        }
        let check = |img: &Image, cam: &Camera, channels: usize, name: &str, which: &str| {
            let want = (cam.width as usize, cam.height as usize, channels);
            if (img.width, img.height, img.channels) != want {
                return Err(RgbdError::invalid(
                    name,
                    format!(
                        "expected {}x{}x{} (the {which} camera of the camera file), found {}x{}x{}",
                        want.0, want.1, want.2, img.width, img.height, img.channels
                    ),
                ));
            }
            Ok(())
        };
        for (i, c) in color.iter().enumerate() {
            check(c, &cameras.color, 3, &names.color(i), "colour")?;
        }
        for (i, d) in depth.iter().enumerate() {
            check(d, &cameras.depth, 1, &names.depth(i), "depth")?;
        }
        check(&background, &cameras.depth, 1, &names.background, "depth")?;
        let capture = Capture {
            color,
            depth,
            background,
            cameras,
        };
        for i in 0..capture.depth.len() {
            let count = capture.person_mask(i).iter().filter(|&&m| m).count();
            let need = (MIN_PERSON_FRACTION * capture.background.data.len() as f64).ceil() as usize;
            if count < need {
                return Err(RgbdError::invalid(
                    &names.depth(i),
                    format!(
                        "no person in view: {count} pixels are clearly in front of the \
                         background, expected at least {need}"
                    ),
                ));
            }
        }
        Ok(capture)
    }

    /// Reads the PNGs and `CAM.json` and validates them (errors name the file).
    pub fn load(
        color: &[&Path],
        depth: &[&Path],
        background: &Path,
        camera: &Path,
    ) -> Result<Self, RgbdError> {
        let cameras = RgbdCameras::load(camera)?;
        let color_imgs = color
            .iter()
            .map(|p| load_color_png(p))
            .collect::<Result<_, _>>()?;
        let depth_imgs = depth
            .iter()
            .map(|p| load_depth_png(p))
            .collect::<Result<_, _>>()?;
        let names = Names {
            color: color.iter().map(|p| p.display().to_string()).collect(),
            depth: depth.iter().map(|p| p.display().to_string()).collect(),
            background: background.display().to_string(),
        };
        Self::new(
            color_imgs,
            depth_imgs,
            load_depth_png(background)?,
            cameras,
            &names,
        )
    }

    /// Number of views.
    pub fn num_views(&self) -> usize {
        self.depth.len()
    }

    /// Pixels of depth view `i` in front of the background by more than the margin (or
    /// with data where the background has none).
    pub fn person_mask(&self, i: usize) -> Vec<bool> {
        self.depth[i]
            .data
            .iter()
            .zip(&self.background.data)
            .map(|(&d, &b)| {
                d > 0.0 && (b <= 0.0 || d < b - PERSON_MARGIN - PERSON_MARGIN_PER_M2 * b * b)
            })
            .collect()
    }

    /// The capture at half resolution (2×2 blocks averaged, depth over valid pixels and not
    /// across depth jumps) with
    /// the cameras scaled to match.
    pub fn half(&self) -> Capture {
        let mut cameras = self.cameras.clone();
        cameras.depth = half_camera(&cameras.depth);
        cameras.color = half_camera(&cameras.color);
        Capture {
            color: self
                .color
                .iter()
                .map(|c| half_image(c, Block::Mean))
                .collect(),
            depth: self
                .depth
                .iter()
                .map(|d| half_image(d, Block::Surface))
                .collect(),
            // no jump rule: a block dropped by noise would make the person mask see a person
            background: half_image(&self.background, Block::Valid),
            cameras,
        }
    }
}

/// Names of the capture's images for error messages.
#[derive(Clone, Debug, Default)]
pub struct Names {
    /// Per colour view.
    pub color: Vec<String>,
    /// Per depth view.
    pub depth: Vec<String>,
    /// The background depth shot.
    pub background: String,
}

impl Names {
    fn color(&self, i: usize) -> String {
        self.color
            .get(i)
            .cloned()
            .unwrap_or_else(|| format!("colour image {i}"))
    }
    fn depth(&self, i: usize) -> String {
        self.depth
            .get(i)
            .cloned()
            .unwrap_or_else(|| format!("depth image {i}"))
    }
}

/// An 8-bit RGB(A) PNG as a 3-channel image in `[0, 1]` (alpha dropped).
pub fn load_color_png(path: &Path) -> Result<Image, RgbdError> {
    let name = path.display().to_string();
    let img = image::open(path).map_err(|e| RgbdError::invalid(&name, e.to_string()))?;
    if !matches!(
        img.color(),
        image::ColorType::Rgb8 | image::ColorType::Rgba8
    ) {
        return Err(RgbdError::invalid(
            &name,
            format!("expected an 8-bit RGB colour PNG, found {:?}", img.color()),
        ));
    }
    let rgb = img.to_rgb8();
    let (w, h) = rgb.dimensions();
    let data = rgb.into_raw().iter().map(|&v| v as f64 / 255.0).collect();
    Ok(Image::from_data(w as usize, h as usize, 3, data)?)
}

/// A 16-bit greyscale PNG in millimetres as a 1-channel depth image in metres (0 = no data).
pub fn load_depth_png(path: &Path) -> Result<Image, RgbdError> {
    let name = path.display().to_string();
    let img = image::open(path).map_err(|e| RgbdError::invalid(&name, e.to_string()))?;
    let image::DynamicImage::ImageLuma16(grey) = img else {
        return Err(RgbdError::invalid(
            &name,
            format!(
                "expected a 16-bit greyscale depth PNG in millimetres, found {:?}",
                img.color()
            ),
        ));
    };
    let (w, h) = grey.dimensions();
    let data = grey.into_raw().iter().map(|&v| v as f64 / 1000.0).collect();
    Ok(Image::from_data(w as usize, h as usize, 1, data)?)
}

/// `camera` for an image of half the size: pixel `i` of the half image covers pixels `2i, 2i+1`.
fn half_camera(camera: &Camera) -> Camera {
    Camera {
        fx: camera.fx / 2.0,
        fy: camera.fy / 2.0,
        cx: (camera.cx - 0.5) / 2.0,
        cy: (camera.cy - 0.5) / 2.0,
        width: (camera.width / 2).max(1),
        height: (camera.height / 2).max(1),
        ..camera.clone()
    }
}

/// A 2×2 depth block whose valid values span more than this has no depth at half resolution
/// (metres; the Kinect-like noise alone rarely spans it, 3.7σ at 3 m): its mean would be a mixed
/// pixel between two surfaces, on neither, which biases the point term at silhouettes.
const DEPTH_JUMP: f64 = 0.05;

/// How [`half_image`] averages a 2×2 block.
#[derive(Clone, Copy, PartialEq)]
enum Block {
    /// All values.
    Mean,
    /// The positive values (0 when none).
    Valid,
    /// The positive values, 0 when none or when they span more than [`DEPTH_JUMP`].
    Surface,
}

/// 2×2 block means.
fn half_image(img: &Image, block: Block) -> Image {
    let (w, h, c) = (
        (img.width / 2).max(1),
        (img.height / 2).max(1),
        img.channels,
    );
    let mut data = vec![0.0; w * h * c];
    for y in 0..h {
        for x in 0..w {
            for ch in 0..c {
                let (mut sum, mut n) = (0.0, 0);
                let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
                for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                    let (sx, sy) = (
                        (2 * x + dx).min(img.width - 1),
                        (2 * y + dy).min(img.height - 1),
                    );
                    let v = img.data[img.index(sx, sy, ch)];
                    if block == Block::Mean || v > 0.0 {
                        sum += v;
                        n += 1;
                        (lo, hi) = (lo.min(v), hi.max(v));
                    }
                }
                let mixed = block == Block::Surface && hi - lo > DEPTH_JUMP;
                data[(y * w + x) * c + ch] = if n > 0 && !mixed { sum / n as f64 } else { 0.0 };
            }
        }
    }
    Image {
        width: w,
        height: h,
        channels: c,
        data,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn half_camera_keeps_projections() {
        let mut cam = Camera::pinhole(200.0, 64, 48);
        cam.cx = 30.2;
        cam.t = glam::DVec3::new(0.0, 0.0, 2.0);
        let half = half_camera(&cam);
        let p = [glam::DVec3::new(0.1, -0.2, 0.3)];
        let (full, small) = (cam.project(&p).unwrap(), half.project(&p).unwrap());
        // a full-resolution pixel u lies at (u − 0.5) / 2 in the half image
        for d in 0..2 {
            assert!((small.uv[0][d] - (full.uv[0][d] - 0.5) / 2.0).abs() < 1e-12);
        }
    }

    #[test]
    fn depth_means_skip_missing_data() {
        let img = Image::from_data(2, 2, 1, vec![1.0, 0.0, 3.0, 0.0]).unwrap();
        assert_eq!(half_image(&img, Block::Valid).data, vec![2.0]);
        let near = Image::from_data(2, 2, 1, vec![1.0, 0.0, 1.03, 0.0]).unwrap();
        assert!((half_image(&near, Block::Surface).data[0] - 1.015).abs() < 1e-12);
        assert_eq!(half_image(&img, Block::Mean).data, vec![1.0]);
        // a block across a depth jump (body in front of a wall) has no depth, not a mixed one
        let edge = Image::from_data(2, 2, 1, vec![2.0, 2.01, 3.5, 0.0]).unwrap();
        assert_eq!(half_image(&edge, Block::Surface).data, vec![0.0]);
        assert!((half_image(&edge, Block::Valid).data[0] - 2.503_333).abs() < 1e-6);
    }
}
