//! OpenCV pinhole camera with radial/tangential distortion, and its Jacobians (thesis Sec 4.4.2).
//!
//! A world point `p` maps to camera space `q = R(rt) p + t` (Rodrigues rotation), to normalised
//! coordinates `(x, y) = (q_x / q_z, q_y / q_z)`, is distorted with OpenCV's model
//! `(k1, k2, p1, p2, k3)` and lands at pixel `(u, v) = (fx x'' + cx, fy y'' + cy)`.
//! Pixel `(i, j)` (column, row) is centred at `(u, v) = (i, j)`, as in OpenCV.
//!
//! A camera file (`CAM.json`, [`CameraFile`]) holds one camera or an RGB-D pair in one schema.

use std::path::Path;

use bodykit_autodiff::{rotation::rodrigues, Jet, Scalar};
use glam::{DMat3, DVec3, Vec3};
use serde_json::Value;

use crate::DrError;

/// Undistortion fixed-point iterations of [`Camera::unproject`] (OpenCV's `undistortPoints`
/// default is 5).
const UNDISTORT_ITERS: usize = 8;

/// Number of camera parameters: `fx fy cx cy k1 k2 p1 p2 k3 rt(3) t(3)`.
pub const NUM_CAMERA_PARAMS: usize = 15;

/// Names of the camera parameters in [`Camera::params`] order.
pub const CAMERA_PARAM_NAMES: [&str; NUM_CAMERA_PARAMS] = [
    "fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3", "rt0", "rt1", "rt2", "t0", "t1", "t2",
];

/// Intrinsics, distortion, extrinsics and image size of an OpenCV camera.
#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    /// Focal lengths in pixels.
    pub fx: f64,
    /// Focal length along image rows, in pixels.
    pub fy: f64,
    /// Principal point, pixels.
    pub cx: f64,
    /// Principal point row, pixels.
    pub cy: f64,
    /// Distortion `[k1, k2, p1, p2, k3]` (OpenCV order).
    pub dist: [f64; 5],
    /// World-to-camera rotation as a Rodrigues vector (radians).
    pub rt: DVec3,
    /// World-to-camera translation (metres).
    pub t: DVec3,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
}

/// Projected vertices with their Jacobians w.r.t. the vertex positions.
#[derive(Clone, Debug, Default)]
pub struct Projection {
    /// Pixel coordinates `(u, v)` per vertex.
    pub uv: Vec<[f64; 2]>,
    /// Camera-space depth `q_z` per vertex (metres).
    pub depth: Vec<f64>,
    /// `∂(u, v)/∂p` per vertex: the gradients of u and of v.
    pub duv_dp: Vec<[DVec3; 2]>,
    /// `∂q_z/∂p` per vertex (the third row of R).
    pub dz_dp: Vec<DVec3>,
}

impl Projection {
    /// The rasteriser's input vertices: pixel `(u, v)` and camera depth, in f32.
    pub fn raster_vertices(&self) -> Vec<Vec3> {
        self.uv
            .iter()
            .zip(&self.depth)
            .map(|(uv, &z)| Vec3::new(uv[0] as f32, uv[1] as f32, z as f32))
            .collect()
    }
}

impl Camera {
    /// An undistorted camera at the origin looking down +z with focal length `f` and the
    /// principal point at the image centre.
    pub fn pinhole(f: f64, width: u32, height: u32) -> Self {
        Camera {
            fx: f,
            fy: f,
            cx: (width as f64 - 1.0) / 2.0,
            cy: (height as f64 - 1.0) / 2.0,
            dist: [0.0; 5],
            rt: DVec3::ZERO,
            t: DVec3::ZERO,
            width,
            height,
        }
    }

    /// The 15 parameters in [`CAMERA_PARAM_NAMES`] order.
    pub fn params(&self) -> [f64; NUM_CAMERA_PARAMS] {
        let mut p = [0.0; NUM_CAMERA_PARAMS];
        p[..4].copy_from_slice(&[self.fx, self.fy, self.cx, self.cy]);
        p[4..9].copy_from_slice(&self.dist);
        self.rt.write_to_slice(&mut p[9..12]);
        self.t.write_to_slice(&mut p[12..]);
        p
    }

    /// This camera with its 15 parameters replaced (image size kept).
    pub fn with_params(&self, p: &[f64]) -> Result<Self, DrError> {
        if p.len() != NUM_CAMERA_PARAMS {
            return Err(DrError::invalid(
                "camera parameters",
                format!("expected {NUM_CAMERA_PARAMS} values, found {}", p.len()),
            ));
        }
        Ok(Camera {
            fx: p[0],
            fy: p[1],
            cx: p[2],
            cy: p[3],
            dist: [p[4], p[5], p[6], p[7], p[8]],
            rt: DVec3::from_slice(&p[9..]),
            t: DVec3::from_slice(&p[12..]),
            width: self.width,
            height: self.height,
        })
    }

    /// Checks that parameters are finite, focal lengths positive and the image size within the
    /// rasteriser's limits ([`crate::raster::check_image_size`]).
    pub fn validate(&self) -> Result<(), DrError> {
        if let Some(i) = self.params().iter().position(|v| !v.is_finite()) {
            return Err(DrError::invalid(
                "camera",
                format!("parameter {} is not finite", CAMERA_PARAM_NAMES[i]),
            ));
        }
        if self.fx <= 0.0 || self.fy <= 0.0 {
            return Err(DrError::invalid(
                "camera",
                format!(
                    "focal lengths must be positive, found fx={} fy={}",
                    self.fx, self.fy
                ),
            ));
        }
        crate::raster::check_image_size(self.width, self.height)?;
        Ok(())
    }

    /// Projects `points` and their Jacobians w.r.t. the points (analytic, checked against
    /// Jets and finite differences in the tests). Errors on non-finite points or points not in
    /// front of the camera (`q_z <= 0`), naming the first offending vertex.
    pub fn project(&self, points: &[DVec3]) -> Result<Projection, DrError> {
        self.validate()?;
        let r = self.rotation();
        let mut out = Projection {
            uv: Vec::with_capacity(points.len()),
            depth: Vec::with_capacity(points.len()),
            duv_dp: Vec::with_capacity(points.len()),
            dz_dp: Vec::with_capacity(points.len()),
        };
        for (i, p) in points.iter().enumerate() {
            if !p.is_finite() {
                return Err(DrError::invalid(
                    "vertices",
                    format!("vertex {i} is not finite: {p}"),
                ));
            }
            let q = r * *p + self.t;
            if q.z <= 0.0 {
                return Err(DrError::invalid(
                    "vertices",
                    format!("vertex {i} is behind the camera (camera-space z = {})", q.z),
                ));
            }
            let (uv, dq) = self.distort_with_jacobian(q);
            // ∂uv/∂p = ∂uv/∂q · R, i.e. Rᵀ times each row.
            out.uv.push(uv);
            out.depth.push(q.z);
            out.duv_dp.push(dq.map(|row| r.transpose() * row));
            out.dz_dp.push(r.row(2));
        }
        Ok(out)
    }

    /// Pixel position of camera-space point `q` and `∂(u, v)/∂q`.
    fn distort_with_jacobian(&self, q: DVec3) -> ([f64; 2], [DVec3; 2]) {
        let [k1, k2, p1, p2, k3] = self.dist;
        let iz = 1.0 / q.z;
        let (x, y) = (q.x * iz, q.y * iz);
        let r2 = x * x + y * y;
        let radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
        let drad = k1 + r2 * (2.0 * k2 + 3.0 * k3 * r2);
        let xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
        let yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
        let dxd_dx = radial + 2.0 * x * x * drad + 2.0 * p1 * y + 6.0 * p2 * x;
        let dxd_dy = 2.0 * x * y * drad + 2.0 * p1 * x + 2.0 * p2 * y;
        let dyd_dx = 2.0 * x * y * drad + 2.0 * p1 * x + 2.0 * p2 * y;
        let dyd_dy = radial + 2.0 * y * y * drad + 6.0 * p1 * y + 2.0 * p2 * x;
        // ∂(x, y)/∂q = [[1/z, 0, -x/z], [0, 1/z, -y/z]]
        let row =
            |a: f64, b: f64, f: f64| DVec3::new(f * a * iz, f * b * iz, -f * (a * x + b * y) * iz);
        (
            [self.fx * xd + self.cx, self.fy * yd + self.cy],
            [row(dxd_dx, dxd_dy, self.fx), row(dyd_dx, dyd_dy, self.fy)],
        )
    }

    /// World point of pixel `(u, v)` at camera-space depth `z`: the inverse of
    /// [`Camera::project`], distortion undone by OpenCV's fixed-point iteration.
    pub fn unproject(&self, u: f64, v: f64, z: f64) -> DVec3 {
        let [k1, k2, p1, p2, k3] = self.dist;
        let (xd, yd) = ((u - self.cx) / self.fx, (v - self.cy) / self.fy);
        let (mut x, mut y) = (xd, yd);
        for _ in 0..UNDISTORT_ITERS {
            let r2 = x * x + y * y;
            let radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
            let dx = 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
            let dy = p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
            x = (xd - dx) / radial;
            y = (yd - dy) / radial;
        }
        // p = Rᵀ (q − t)
        self.rotation().transpose() * (DVec3::new(x * z, y * z, z) - self.t)
    }

    /// The camera centre in world coordinates, `−Rᵀ t`.
    pub fn centre(&self) -> DVec3 {
        -(self.rotation().transpose() * self.t)
    }

    /// The world-to-camera rotation R(rt).
    pub fn rotation(&self) -> DMat3 {
        DMat3::from_cols_array(&rodrigues(self.rt.as_ref())).transpose()
    }

    /// Reads a one-camera `CAM.json` ([`CameraFile`]); errors name the file and the field.
    pub fn load(path: &Path) -> Result<Self, DrError> {
        let file = path.display().to_string();
        Self::from_json_str(&read_camera_file(path)?, &file)
    }

    /// Parses a one-camera `CAM.json` (`file` names it in errors).
    pub fn from_json_str(text: &str, file: &str) -> Result<Self, DrError> {
        match CameraFile::from_json_str(text, file)? {
            CameraFile::Single(c) => Ok(c),
            CameraFile::Rgbd(_) => Err(file_error(
                file,
                "holds an RGB-D pair (`depth` and `color` objects); one camera has fx … height \
                 at the top level beside `rt` and `t`",
            )),
        }
    }

    /// `∂(u, v, q_z)/∂camera` per point: three rows of [`NUM_CAMERA_PARAMS`] columns, from Jets.
    pub fn param_jacobian(&self, points: &[DVec3]) -> Vec<[[f64; NUM_CAMERA_PARAMS]; 3]> {
        let c = Jet::<NUM_CAMERA_PARAMS>::vars(self.params());
        let r = rodrigues(&[c[9], c[10], c[11]]);
        points
            .iter()
            .map(|p| {
                let p = p.to_array().map(Jet::constant);
                let [u, v, z] = project_camera_space(&c, &r, p);
                [u.d, v.d, z.d]
            })
            .collect()
    }
}

/// Generic projection of world point `p` given camera parameters `c` (in
/// [`Camera::params`] order) and the precomputed rotation `r = rodrigues(c[9..12])`:
/// returns `[u, v, q_z]`. Used with Jets for the camera Jacobian and in tests; generic over
/// autodiff's [`Scalar`], which glam vectors cannot hold, so points are `[S; 3]` here.
pub fn project_camera_space<S: Scalar>(
    c: &[S; NUM_CAMERA_PARAMS],
    r: &[S; 9],
    p: [S; 3],
) -> [S; 3] {
    let q: [S; 3] = std::array::from_fn(|a| {
        r[3 * a] * p[0] + r[3 * a + 1] * p[1] + r[3 * a + 2] * p[2] + c[12 + a]
    });
    let (x, y) = (q[0] / q[2], q[1] / q[2]);
    let [k1, k2, p1, p2, k3] = [c[4], c[5], c[6], c[7], c[8]];
    let r2 = x * x + y * y;
    let radial = r2 * (k1 + r2 * (k2 + r2 * k3)) + 1.0;
    let xd = x * radial + p1 * x * y * 2.0 + p2 * (r2 + x * x * 2.0);
    let yd = y * radial + p1 * (r2 + y * y * 2.0) + p2 * x * y * 2.0;
    [c[0] * xd + c[2], c[1] * yd + c[3], q[2]]
}

/// Generic projection of world point `p` with camera parameters `c`: `[u, v, q_z]`.
pub fn project_point<S: Scalar>(c: &[S; NUM_CAMERA_PARAMS], p: [S; 3]) -> [S; 3] {
    let r = rodrigues(&[c[9], c[10], c[11]]);
    project_camera_space(c, &r, p)
}

/// Largest focal length a camera file may give (pixels): 1e6 px sees a 640 px image as 0.04°,
/// beyond any lens a body is filmed with; larger values are typing errors (e.g. µm for px).
pub const MAX_FOCAL_PX: f64 = 1e6;

/// The intrinsic keys of a camera in a camera file, in file order.
const INTRINSIC_KEYS: [&str; 11] = [
    "fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3", "width", "height",
];

/// A `CAM.json` in OpenCV conventions (metres, radians; `x_cam = R(rt) x_world + t`). Both
/// layouts share the intrinsic keys `fx fy cx cy` (pixels), `k1 k2 p1 p2 k3`, `width height`
/// and the top-level extrinsics `rt` (Rodrigues) and `t`:
/// - one camera (`bodykit render`): the intrinsics at the top level;
/// - an RGB-D pair (`bodykit fit rgbd`): the intrinsics in objects `depth` and `color`, `rt`/`t`
///   of the depth camera, and `color_offset_guess`.
///
/// Limits: every value finite, `0 < fx, fy ≤` [`MAX_FOCAL_PX`], `width` and `height` positive
/// integers within the rasteriser's limits. A UTF-8 byte-order mark is skipped.
#[derive(Clone, Debug, PartialEq)]
pub enum CameraFile {
    /// One camera, extrinsics included.
    Single(Camera),
    /// A depth and a colour camera.
    Rgbd(RgbdCameras),
}

/// Depth and colour cameras of an RGB-D capture (fixed for all views; the person turns). The
/// colour camera sits at the depth camera shifted by an offset (added to `t`, i.e. in
/// depth-camera coordinates) that a fit estimates, starting from `color_offset_guess`.
#[derive(Clone, Debug, PartialEq)]
pub struct RgbdCameras {
    /// The depth camera, extrinsics included.
    pub depth: Camera,
    /// The colour camera's intrinsics and size, with the depth camera's extrinsics (offset 0).
    pub color: Camera,
    /// Start of the colour-camera offset, metres, depth-camera coordinates.
    pub color_offset_guess: DVec3,
}

impl RgbdCameras {
    /// The colour camera at `offset` from the depth camera.
    pub fn color_at(&self, offset: DVec3) -> Camera {
        let mut c = self.color.clone();
        c.t = self.depth.t + offset;
        c
    }

    /// Reads an RGB-D `CAM.json` ([`CameraFile`]); errors name the file and the field.
    pub fn load(path: &Path) -> Result<Self, DrError> {
        let file = path.display().to_string();
        Self::from_json_str(&read_camera_file(path)?, &file)
    }

    /// Parses an RGB-D `CAM.json` (`file` names it in errors).
    pub fn from_json_str(text: &str, file: &str) -> Result<Self, DrError> {
        match CameraFile::from_json_str(text, file)? {
            CameraFile::Rgbd(c) => Ok(c),
            CameraFile::Single(_) => Err(file_error(
                file,
                "holds one camera; an RGB-D capture needs objects `depth` and `color` (fx … \
                 height each) beside `rt`, `t` and `color_offset_guess`",
            )),
        }
    }
}

impl CameraFile {
    /// Parses `CAM.json` text (`file` names it in errors): the RGB-D layout when the top level
    /// has `depth` or `color`, else one camera.
    pub fn from_json_str(text: &str, file: &str) -> Result<Self, DrError> {
        // A UTF-8 byte-order mark, as some Windows editors write, is not JSON.
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let root: Value =
            serde_json::from_str(text).map_err(|e| file_error(file, &format!("not JSON: {e}")))?;
        if !root.is_object() {
            return Err(file_error(file, "not a JSON object"));
        }
        let (rt, t) = (vec3(&root, "rt", file)?, vec3(&root, "t", file)?);
        if root.get("depth").is_none() && root.get("color").is_none() {
            return Ok(CameraFile::Single(camera(&root, "", file, rt, t)?));
        }
        let field = |name: &str| root.get(name).ok_or_else(|| missing(file, name));
        Ok(CameraFile::Rgbd(RgbdCameras {
            depth: camera(field("depth")?, "depth.", file, rt, t)?,
            color: camera(field("color")?, "color.", file, rt, t)?,
            color_offset_guess: vec3(&root, "color_offset_guess", file)?,
        }))
    }

    /// The `CAM.json` text (the inverse of [`CameraFile::from_json_str`]); vectors are written
    /// as JSON arrays (`to_array`: glam is built without serde).
    pub fn to_json(&self) -> String {
        match self {
            CameraFile::Single(c) => {
                let mut v = intrinsics_json(c);
                v["rt"] = c.rt.to_array().into();
                v["t"] = c.t.to_array().into();
                v.to_string()
            }
            CameraFile::Rgbd(c) => serde_json::json!({
                "depth": intrinsics_json(&c.depth),
                "color": intrinsics_json(&c.color),
                "rt": c.depth.rt.to_array(),
                "t": c.depth.t.to_array(),
                "color_offset_guess": c.color_offset_guess.to_array(),
            })
            .to_string(),
        }
    }
}

/// The text of the camera file at `path`.
fn read_camera_file(path: &Path) -> Result<String, DrError> {
    std::fs::read_to_string(path)
        .map_err(|e| DrError::invalid("camera file", format!("{}: {e}", path.display())))
}

fn file_error(file: &str, detail: &str) -> DrError {
    DrError::invalid("camera file", format!("{file}: {detail}"))
}

fn missing(file: &str, key: &str) -> DrError {
    file_error(file, &format!("missing field `{key}`"))
}

/// Field `key` of `obj`: an array of 3 finite numbers.
fn vec3(obj: &Value, key: &str, file: &str) -> Result<DVec3, DrError> {
    let bad = || {
        file_error(
            file,
            &format!("field `{key}` must be an array of 3 finite numbers"),
        )
    };
    let a = obj.get(key).ok_or_else(|| missing(file, key))?;
    let a = a.as_array().filter(|a| a.len() == 3).ok_or_else(bad)?;
    let mut out = DVec3::ZERO;
    for (o, v) in out.as_mut().iter_mut().zip(a) {
        *o = v.as_f64().filter(|v| v.is_finite()).ok_or_else(bad)?;
    }
    Ok(out)
}

/// The camera of intrinsics object `obj` (keys named `{prefix}{key}` in errors) with
/// extrinsics `rt`, `t`, checked against the limits of [`CameraFile`].
fn camera(obj: &Value, prefix: &str, file: &str, rt: DVec3, t: DVec3) -> Result<Camera, DrError> {
    let mut v = [0.0; 11];
    for (o, key) in v.iter_mut().zip(INTRINSIC_KEYS) {
        let field = format!("{prefix}{key}");
        *o = obj
            .get(key)
            .ok_or_else(|| missing(file, &field))?
            .as_f64()
            .filter(|v| v.is_finite())
            .ok_or_else(|| file_error(file, &format!("field `{field}` must be a finite number")))?;
    }
    for (f, key) in [(v[0], "fx"), (v[1], "fy")] {
        if !(f > 0.0 && f <= MAX_FOCAL_PX) {
            return Err(file_error(
                file,
                &format!(
                    "field `{prefix}{key}` must be in (0, {MAX_FOCAL_PX:e}] pixels, found {f}"
                ),
            ));
        }
    }
    let size = |x: f64, key: &str| {
        if x >= 1.0 && x.fract() == 0.0 && x <= u32::MAX as f64 {
            Ok(x as u32)
        } else {
            Err(file_error(
                file,
                &format!("field `{prefix}{key}` must be a positive integer, found {x}"),
            ))
        }
    };
    let cam = Camera {
        fx: v[0],
        fy: v[1],
        cx: v[2],
        cy: v[3],
        dist: [v[4], v[5], v[6], v[7], v[8]],
        rt,
        t,
        width: size(v[9], "width")?,
        height: size(v[10], "height")?,
    };
    cam.validate().map_err(|e| match prefix.strip_suffix('.') {
        Some(name) => file_error(file, &format!("camera `{name}`: {e}")),
        None => file_error(file, &e.to_string()),
    })?;
    Ok(cam)
}

/// The intrinsics object of `c` (keys in file order).
fn intrinsics_json(c: &Camera) -> Value {
    let v = [
        c.fx,
        c.fy,
        c.cx,
        c.cy,
        c.dist[0],
        c.dist[1],
        c.dist[2],
        c.dist[3],
        c.dist[4],
        c.width as f64,
        c.height as f64,
    ];
    Value::Object(
        INTRINSIC_KEYS
            .iter()
            .zip(v)
            .map(|(k, v)| (k.to_string(), Value::from(v)))
            .collect(),
    )
}
