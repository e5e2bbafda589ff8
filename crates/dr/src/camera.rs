//! OpenCV pinhole camera with radial/tangential distortion, and its Jacobians (thesis Sec 4.4.2).
//!
//! A world point `p` maps to camera space `q = R(rt) p + t` (Rodrigues rotation), to normalised
//! coordinates `(x, y) = (q_x / q_z, q_y / q_z)`, is distorted with OpenCV's model
//! `(k1, k2, p1, p2, k3)` and lands at pixel `(u, v) = (fx x'' + cx, fy y'' + cy)`.
//! Pixel `(i, j)` (column, row) is centred at `(u, v) = (i, j)`, as in OpenCV.

use bodykit_autodiff::{rotation::rodrigues, Jet, Scalar};

use crate::DrError;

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
    pub rt: [f64; 3],
    /// World-to-camera translation (metres).
    pub t: [f64; 3],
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
    /// `∂(u, v)/∂p` per vertex: two rows of three.
    pub duv_dp: Vec<[[f64; 3]; 2]>,
    /// `∂q_z/∂p` per vertex (the third row of R).
    pub dz_dp: Vec<[f64; 3]>,
}

impl Projection {
    /// The rasteriser's input vertices: pixel `(u, v)` and camera depth, in f32.
    pub fn raster_vertices(&self) -> Vec<[f32; 3]> {
        self.uv
            .iter()
            .zip(&self.depth)
            .map(|(uv, &z)| [uv[0] as f32, uv[1] as f32, z as f32])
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
            rt: [0.0; 3],
            t: [0.0; 3],
            width,
            height,
        }
    }

    /// The 15 parameters in [`CAMERA_PARAM_NAMES`] order.
    pub fn params(&self) -> [f64; NUM_CAMERA_PARAMS] {
        let mut p = [0.0; NUM_CAMERA_PARAMS];
        p[..4].copy_from_slice(&[self.fx, self.fy, self.cx, self.cy]);
        p[4..9].copy_from_slice(&self.dist);
        p[9..12].copy_from_slice(&self.rt);
        p[12..].copy_from_slice(&self.t);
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
            rt: [p[9], p[10], p[11]],
            t: [p[12], p[13], p[14]],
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
    pub fn project(&self, points: &[[f64; 3]]) -> Result<Projection, DrError> {
        self.validate()?;
        let r = rodrigues(&self.rt);
        let mut out = Projection {
            uv: Vec::with_capacity(points.len()),
            depth: Vec::with_capacity(points.len()),
            duv_dp: Vec::with_capacity(points.len()),
            dz_dp: Vec::with_capacity(points.len()),
        };
        for (i, p) in points.iter().enumerate() {
            if p.iter().any(|c| !c.is_finite()) {
                return Err(DrError::invalid(
                    "vertices",
                    format!("vertex {i} is not finite: {p:?}"),
                ));
            }
            let q: [f64; 3] = std::array::from_fn(|a| {
                r[3 * a] * p[0] + r[3 * a + 1] * p[1] + r[3 * a + 2] * p[2] + self.t[a]
            });
            if q[2] <= 0.0 {
                return Err(DrError::invalid(
                    "vertices",
                    format!(
                        "vertex {i} is behind the camera (camera-space z = {})",
                        q[2]
                    ),
                ));
            }
            let (uv, dq) = self.distort_with_jacobian(q);
            // ∂uv/∂p = ∂uv/∂q · R
            let duv = std::array::from_fn(|a| {
                std::array::from_fn(|b| (0..3).map(|c| dq[a][c] * r[3 * c + b]).sum())
            });
            out.uv.push(uv);
            out.depth.push(q[2]);
            out.duv_dp.push(duv);
            out.dz_dp.push([r[6], r[7], r[8]]);
        }
        Ok(out)
    }

    /// Pixel position of camera-space point `q` and `∂(u, v)/∂q`.
    fn distort_with_jacobian(&self, q: [f64; 3]) -> ([f64; 2], [[f64; 3]; 2]) {
        let [k1, k2, p1, p2, k3] = self.dist;
        let iz = 1.0 / q[2];
        let (x, y) = (q[0] * iz, q[1] * iz);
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
        let row = |a: f64, b: f64, f: f64| [f * a * iz, f * b * iz, -f * (a * x + b * y) * iz];
        (
            [self.fx * xd + self.cx, self.fy * yd + self.cy],
            [row(dxd_dx, dxd_dy, self.fx), row(dyd_dx, dyd_dy, self.fy)],
        )
    }

    /// `∂(u, v, q_z)/∂camera` per point: three rows of [`NUM_CAMERA_PARAMS`] columns, from Jets.
    pub fn param_jacobian(&self, points: &[[f64; 3]]) -> Vec<[[f64; NUM_CAMERA_PARAMS]; 3]> {
        let c = Jet::<NUM_CAMERA_PARAMS>::vars(self.params());
        let r = rodrigues(&[c[9], c[10], c[11]]);
        points
            .iter()
            .map(|p| {
                let p = p.map(Jet::constant);
                let [u, v, z] = project_camera_space(&c, &r, p);
                [u.d, v.d, z.d]
            })
            .collect()
    }
}

/// Generic projection of world point `p` given camera parameters `c` (in
/// [`Camera::params`] order) and the precomputed rotation `r = rodrigues(c[9..12])`:
/// returns `[u, v, q_z]`. Used with Jets for the camera Jacobian and in tests.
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
