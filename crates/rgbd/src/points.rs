//! Depth pixels back to world points ([`Camera::unproject`]) and the floor plane of the
//! background shot: RANSAC over planes seen edge-on by the camera (a floor, not a back wall),
//! refined by least squares.

use bodykit_autodiff::rotation::rodrigues;
use bodykit_smpl::kinematics::{cross, dot, sub};

use bodykit_dr::camera::Camera;
use bodykit_dr::image::Image;
use bodykit_dr::DrError;

/// Row-major indices of the pixels of `depth` (metres, 0 = no data) with data where `keep`
/// holds.
pub fn depth_pixels(depth: &Image, keep: impl Fn(usize) -> bool) -> Vec<usize> {
    (0..depth.width * depth.height)
        .filter(|&p| depth.data[p] > 0.0 && keep(p))
        .collect()
}

/// World point of pixel `p` (row-major) of `depth`.
pub fn pixel_point(camera: &Camera, depth: &Image, p: usize) -> [f64; 3] {
    let (u, v) = ((p % depth.width) as f64, (p / depth.width) as f64);
    camera.unproject(u, v, depth.data[p])
}

/// World points of the pixels of `depth` (metres, 0 = no data) where `keep` holds.
pub fn depth_points(camera: &Camera, depth: &Image, keep: impl Fn(usize) -> bool) -> Vec<[f64; 3]> {
    depth_pixels(depth, keep)
        .into_iter()
        .map(|p| pixel_point(camera, depth, p))
        .collect()
}

/// A plane `n · p + d = 0` with unit normal `n` pointing to the camera's side.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    /// Unit normal `n`.
    pub normal: [f64; 3],
    /// Offset `d`.
    pub offset: f64,
}

impl Plane {
    /// Signed distance of `p` (positive on the camera's side).
    pub fn distance(&self, p: [f64; 3]) -> f64 {
        dot(self.normal, p) + self.offset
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
pub fn floor_plane(camera: &Camera, background: &Image) -> Result<Plane, DrError> {
    let pts = depth_points(camera, background, |_| true);
    let no_floor = || {
        DrError::invalid(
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
    let r = rodrigues(&camera.rt);
    let view = [r[6], r[7], r[8]];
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
        if dot(plane.normal, view).abs() > MAX_VIEW_COSINE {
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
    let inliers: Vec<[f64; 3]> = pts
        .into_iter()
        .filter(|&p| plane.distance(p).abs() < FLOOR_INLIER)
        .collect();
    Ok(refine(&inliers, plane, centre))
}

/// The plane through three points, oriented to `towards`; `None` if they are collinear.
fn plane_through(a: [f64; 3], b: [f64; 3], c: [f64; 3], towards: [f64; 3]) -> Option<Plane> {
    let n = cross(sub(b, a), sub(c, a));
    let len = dot(n, n).sqrt();
    if len < 1e-9 {
        return None;
    }
    Some(orient(n.map(|v| v / len), a, towards))
}

/// The plane of normal `n` through `p`, flipped so that `towards` is on its positive side.
fn orient(n: [f64; 3], p: [f64; 3], towards: [f64; 3]) -> Plane {
    let plane = Plane {
        normal: n,
        offset: -dot(n, p),
    };
    if plane.distance(towards) >= 0.0 {
        plane
    } else {
        Plane {
            normal: n.map(|v| -v),
            offset: -plane.offset,
        }
    }
}

/// Least-squares plane of the inliers (smallest eigenvector of their scatter, by inverse
/// iteration from the RANSAC normal).
fn refine(pts: &[[f64; 3]], start: Plane, towards: [f64; 3]) -> Plane {
    let n = pts.len() as f64;
    let mean: [f64; 3] = std::array::from_fn(|a| pts.iter().map(|p| p[a]).sum::<f64>() / n);
    let mut s = [[0.0; 3]; 3];
    for p in pts {
        let d = sub(*p, mean);
        for a in 0..3 {
            for b in 0..3 {
                s[a][b] += d[a] * d[b];
            }
        }
    }
    let inv = glam::DMat3::from_cols_array_2d(&s);
    if inv.determinant().abs() < 1e-18 {
        return orient(start.normal, mean, towards);
    }
    let inv = inv.inverse();
    let mut v = glam::DVec3::from_array(start.normal);
    for _ in 0..20 {
        v = (inv * v).normalize();
    }
    orient(v.to_array(), mean, towards)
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
        c.rt = r.to_scaled_axis().to_array();
        c.t = (-(r * glam::DVec3::new(0.0, 1.2, 3.0))).to_array();
        c
    }

    #[test]
    fn unproject_inverts_project() {
        let c = camera();
        let p = [0.3, 0.4, 0.5];
        let pr = c.project(&[p]).unwrap();
        let back = c.unproject(pr.uv[0][0], pr.uv[0][1], pr.depth[0]);
        for a in 0..3 {
            assert!((back[a] - p[a]).abs() < 1e-9, "{back:?} vs {p:?}");
        }
        let centre = c.centre();
        assert!((centre[1] - 1.2).abs() < 1e-12 && (centre[2] - 3.0).abs() < 1e-12);
    }

    #[test]
    fn floor_of_a_floor_and_a_wall() {
        let c = camera();
        // background: floor y = 0 up to a wall at z = −2
        let centre = glam::DVec3::from_array(c.centre());
        let r = rodrigues(&c.rt);
        let mut depth = Image::filled(64, 48, 1, 0.0);
        for v in 0..48 {
            for u in 0..64 {
                // ray through the pixel (no distortion for the ray: small error is fine here)
                let q = c.unproject(u as f64, v as f64, 1.0);
                let dir = glam::DVec3::from_array(q) - centre;
                let hits = [(-centre.y / dir.y), (-2.0 - centre.z) / dir.z];
                let s = hits
                    .into_iter()
                    .filter(|s| *s > 0.0)
                    .fold(f64::INFINITY, f64::min);
                let p = centre + dir * s;
                let z = r[6] * p.x + r[7] * p.y + r[8] * p.z + c.t[2];
                depth.data[v * 64 + u] = z;
            }
        }
        let plane = floor_plane(&c, &depth).unwrap();
        assert!((plane.normal[1] - 1.0).abs() < 1e-6, "{plane:?}");
        assert!(plane.offset.abs() < 1e-6, "{plane:?}");
    }
}
