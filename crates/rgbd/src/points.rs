//! Depth pixels back to world points ([`Camera::unproject`]) and the floor plane of the
//! background shot: RANSAC over planes seen edge-on by the camera (a floor, not a back wall),
//! refined by least squares.

use bodykit_dr::camera::Camera;
use bodykit_dr::image::Image;
use bodykit_smpl::rigid::centroid;
use glam::{DMat3, DVec3};

use crate::error::RgbdError;

/// Row-major indices of the pixels of `depth` (metres, 0 = no data) with data where `keep`
/// holds.
pub fn depth_pixels(depth: &Image, keep: impl Fn(usize) -> bool) -> Vec<usize> {
    (0..depth.width * depth.height)
        .filter(|&p| depth.data[p] > 0.0 && keep(p))
        .collect()
}

/// World point of pixel `p` (row-major) of `depth`.
pub fn pixel_point(camera: &Camera, depth: &Image, p: usize) -> DVec3 {
    let (u, v) = ((p % depth.width) as f64, (p / depth.width) as f64);
    camera.unproject(u, v, depth.data[p])
}

/// World points of the pixels of `depth` (metres, 0 = no data) where `keep` holds.
pub fn depth_points(camera: &Camera, depth: &Image, keep: impl Fn(usize) -> bool) -> Vec<DVec3> {
    depth_pixels(depth, keep)
        .into_iter()
        .map(|p| pixel_point(camera, depth, p))
        .collect()
}

/// A plane `n · p + d = 0` with unit normal `n` pointing to the camera's side.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    /// Unit normal `n`.
    pub normal: DVec3,
    /// Offset `d`.
    pub offset: f64,
}

impl Plane {
    /// Signed distance of `p` (positive on the camera's side).
    pub fn distance(&self, p: DVec3) -> f64 {
        self.normal.dot(p) + self.offset
    }
}

/// Inlier distance of the floor RANSAC (metres).
const FLOOR_INLIER: f64 = 0.02;
/// Planes whose normal is within this cosine of the viewing direction are walls, not floors.
const MAX_VIEW_COSINE: f64 = 0.7;
/// RANSAC samples.
const FLOOR_SAMPLES: usize = 400;

/// The floor in the background depth image: the plane with most inliers among those seen
/// edge-on, normal towards the camera. Deterministic (a fixed-seed sample sequence).
pub fn floor_plane(camera: &Camera, background: &Image) -> Result<Plane, RgbdError> {
    let pts = depth_points(camera, background, |_| true);
    let no_floor = || {
        RgbdError::invalid(
            "background depth",
            format!(
                "no floor found: no plane with {} points within {FLOOR_INLIER} m seen edge-on",
                pts.len() / 20
            ),
        )
    };
    if pts.len() < 3 {
        return Err(no_floor());
    }
    let centre = camera.centre();
    let view = camera.rotation().row(2);
    let mut state: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut next = |n: usize| {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state % n as u64) as usize
    };
    let mut best: Option<(usize, Plane)> = None;
    for _ in 0..FLOOR_SAMPLES {
        let [a, b, c] = [next(pts.len()), next(pts.len()), next(pts.len())];
        let Some(plane) = plane_through(pts[a], pts[b], pts[c], centre) else {
            continue;
        };
        if plane.normal.dot(view).abs() > MAX_VIEW_COSINE {
            continue;
        }
        let count = pts
            .iter()
            .filter(|&&p| plane.distance(p).abs() < FLOOR_INLIER)
            .count();
        if best.is_none_or(|(n, _)| count > n) {
            best = Some((count, plane));
        }
    }
    let (count, plane) = best.ok_or_else(no_floor)?;
    if count < pts.len() / 20 {
        return Err(no_floor());
    }
    let inliers: Vec<DVec3> = pts
        .into_iter()
        .filter(|&p| plane.distance(p).abs() < FLOOR_INLIER)
        .collect();
    Ok(refine(&inliers, plane, centre))
}

/// The plane through three points, oriented to `towards`; `None` if they are collinear.
fn plane_through(a: DVec3, b: DVec3, c: DVec3, towards: DVec3) -> Option<Plane> {
    let n = (b - a).cross(c - a);
    let len = n.length();
    if len < 1e-9 {
        return None;
    }
    Some(orient(n / len, a, towards))
}

/// The plane of normal `n` through `p`, flipped so that `towards` is on its positive side.
fn orient(n: DVec3, p: DVec3, towards: DVec3) -> Plane {
    let plane = Plane {
        normal: n,
        offset: -n.dot(p),
    };
    if plane.distance(towards) >= 0.0 {
        plane
    } else {
        Plane {
            normal: -n,
            offset: -plane.offset,
        }
    }
}

/// Least-squares plane of the inliers (smallest eigenvector of their scatter, by inverse
/// iteration from the RANSAC normal).
fn refine(pts: &[DVec3], start: Plane, towards: DVec3) -> Plane {
    let mean = centroid(pts);
    let mut s = DMat3::ZERO;
    for &p in pts {
        let d = p - mean;
        s += DMat3::from_cols(d * d.x, d * d.y, d * d.z);
    }
    if s.determinant().abs() < 1e-18 {
        return orient(start.normal, mean, towards);
    }
    let inv = s.inverse();
    let mut v = start.normal;
    for _ in 0..20 {
        v = (inv * v).normalize();
    }
    orient(v, mean, towards)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A camera 1.2 m above a floor y = 0, looking along −z, tilted down a little.
    fn camera() -> Camera {
        let mut c = Camera::pinhole(60.0, 64, 48);
        c.dist = [0.05, -0.01, 0.001, -0.002, 0.0];
        // world → camera: flip y and z (camera y down, looking along world −z), tilt 0.3 rad
        let r =
            glam::DQuat::from_rotation_x(0.3) * glam::DQuat::from_rotation_x(std::f64::consts::PI);
        c.rt = r.to_scaled_axis();
        c.t = -(r * DVec3::new(0.0, 1.2, 3.0));
        c
    }

    #[test]
    fn unproject_inverts_project() {
        let c = camera();
        let p = DVec3::new(0.3, 0.4, 0.5);
        let pr = c.project(&[p]).unwrap();
        let back = c.unproject(pr.uv[0][0], pr.uv[0][1], pr.depth[0]);
        assert!(back.abs_diff_eq(p, 1e-9), "{back:?} vs {p:?}");
        let centre = c.centre();
        assert!((centre.y - 1.2).abs() < 1e-12 && (centre.z - 3.0).abs() < 1e-12);
    }

    #[test]
    fn floor_of_a_floor_and_a_wall() {
        let c = camera();
        // background: floor y = 0 up to a wall at z = −2
        let centre = c.centre();
        let view = c.rotation().row(2);
        let mut depth = Image::filled(64, 48, 1, 0.0);
        for v in 0..48 {
            for u in 0..64 {
                // ray through the pixel (no distortion for the ray: small error is fine here)
                let q = c.unproject(u as f64, v as f64, 1.0);
                let dir = q - centre;
                let hits = [(-centre.y / dir.y), (-2.0 - centre.z) / dir.z];
                let s = hits
                    .into_iter()
                    .filter(|s| *s > 0.0)
                    .fold(f64::INFINITY, f64::min);
                let p = centre + dir * s;
                let z = view.dot(p) + c.t.z;
                depth.data[v * 64 + u] = z;
            }
        }
        let plane = floor_plane(&c, &depth).unwrap();
        assert!((plane.normal.y - 1.0).abs() < 1e-6, "{plane:?}");
        assert!(plane.offset.abs() < 1e-6, "{plane:?}");
    }
}
