//! Body measurements (cm) of a standing mesh in an SMPL-layout topology (issue #9): height,
//! chest, waist and hip girths, inseam and arm length, as a tape measure would take them.
//!
//! The up axis is +y (the models' rest frame; any yaw and translation give the same numbers).
//! Girths are perimeters of the convex hull (the tape bridges concavities) of the torso's
//! contour in a horizontal slice of the mesh: the slice's intersection segments are grouped
//! into connected contours, and the torso's is the largest one around the spine's vertical
//! axis, so arms and hands in the same plane do not count. Landmarks come from the posed joints
//! (SMPL order; the default model uses it):
//! - chest: 40% of the way from `spine3` up to the shoulder joints (bust level);
//! - waist: the narrowest torso slice between `spine1` and `spine3` (natural waist);
//! - hip: the widest torso slice between 3 cm above the crotch and the `pelvis` joint;
//! - inseam: crotch height above the soles, the crotch being the lowest vertex within 1.5 cm of
//!   the midsagittal plane (through the pelvis, normal along the hip axis) and 15 cm of the
//!   pelvis front/back;
//! - arm length: shoulder → elbow → wrist joint distances, mean of both sides;
//! - height: vertical extent of the mesh.

use std::collections::HashMap;

use glam::DVec3;
use serde::Serialize;

use crate::body_params::{Betas, BodyParams};
use crate::error::SmplError;
use crate::forward::Skinning;
use crate::model::Model;

/// SMPL joint indices used as landmarks.
const PELVIS: usize = 0;
const L_HIP: usize = 1;
const R_HIP: usize = 2;
const SPINE: [usize; 3] = [3, 6, 9];
const SHOULDERS: [usize; 2] = [16, 17];
const ARMS: [[usize; 3]; 2] = [[16, 18, 20], [17, 19, 21]];
/// Joints needed: the SMPL body joints up to the wrists (SMPL+H shares them).
const NUM_LANDMARK_JOINTS: usize = 22;
/// Slices tried when searching the waist's minimum and the hip's maximum girth.
const SEARCH_SLICES: usize = 17;
/// Chest level between `spine3` (0) and the shoulder joints (1).
const CHEST_LEVEL: f64 = 0.4;
/// Crotch search: distance to the midsagittal plane and front/back from the pelvis (metres).
const MIDLINE_HALF_WIDTH: f64 = 0.015;
const MIDLINE_HALF_DEPTH: f64 = 0.15;
/// Lowest hip slice above the crotch (metres).
const HIP_ABOVE_CROTCH: f64 = 0.03;

/// The measurements, in centimetres.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Measurements {
    /// Vertical extent of the mesh.
    pub height: f64,
    /// Torso girth at bust level, 40% of the way from `spine3` to the shoulders.
    pub chest: f64,
    /// Narrowest torso girth between `spine1` and `spine3`.
    pub waist: f64,
    /// Widest torso girth between 3 cm above the crotch and the `pelvis` joint.
    pub hip: f64,
    /// Crotch height above the soles.
    pub inseam: f64,
    /// Shoulder → elbow → wrist joint distance, mean of both sides.
    pub arm_length: f64,
}

impl Measurements {
    /// Names in field order (for tables).
    pub const NAMES: [&'static str; 6] =
        ["height", "chest", "waist", "hip", "inseam", "arm_length"];

    /// The values in [`Measurements::NAMES`] order.
    pub fn values(&self) -> [f64; 6] {
        [
            self.height,
            self.chest,
            self.waist,
            self.hip,
            self.inseam,
            self.arm_length,
        ]
    }
}

/// Measures the mesh `verts` (faces `faces`) whose posed joints are `joints` (SMPL order).
pub fn measure(
    verts: &[DVec3],
    faces: &[[u32; 3]],
    joints: &[DVec3],
) -> Result<Measurements, SmplError> {
    let bad = |key: &str, message: String| SmplError::value("mesh", key, message);
    if joints.len() < NUM_LANDMARK_JOINTS {
        return Err(bad(
            "joints",
            format!(
                "expected at least {NUM_LANDMARK_JOINTS} joints (SMPL order), found {}",
                joints.len()
            ),
        ));
    }
    if let Some(f) = faces
        .iter()
        .position(|f| f.iter().any(|&i| i as usize >= verts.len()))
    {
        return Err(bad(
            "faces",
            format!("face {f} refers to a vertex beyond {}", verts.len()),
        ));
    }
    if verts.is_empty() || verts.iter().any(|v| !v.is_finite()) {
        return Err(bad("vertices", "empty or not finite".into()));
    }
    let y = |j: usize| joints[j].y;
    let (min_y, max_y) = verts
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v.y), hi.max(v.y))
        });
    // the spine's vertical axis: mean horizontal position of pelvis and spine joints
    let axis = {
        let ids = [PELVIS, SPINE[0], SPINE[1], SPINE[2]];
        let mean = ids.iter().map(|&j| joints[j]).sum::<DVec3>() / ids.len() as f64;
        [mean.x, mean.z]
    };
    let girth_at = |h: f64| torso_girth(verts, faces, h, axis);
    let shoulder_y = (y(SHOULDERS[0]) + y(SHOULDERS[1])) / 2.0;
    let chest_y = y(SPINE[2]) + CHEST_LEVEL * (shoulder_y - y(SPINE[2]));
    let chest = girth_at(chest_y)
        .ok_or_else(|| bad("chest", format!("no torso contour at y = {chest_y:.3}")))?;
    let waist = search(y(SPINE[0]), y(SPINE[2]), &girth_at, f64::min)
        .ok_or_else(|| bad("waist", "no torso contour between spine1 and spine3".into()))?;
    let crotch_y = crotch_height(verts, joints).ok_or_else(|| {
        bad(
            "inseam",
            "no vertex near the midline below the pelvis".into(),
        )
    })?;
    let hip = search(crotch_y + HIP_ABOVE_CROTCH, y(PELVIS), &girth_at, f64::max)
        .ok_or_else(|| bad("hip", "no torso contour between crotch and pelvis".into()))?;
    let dist = |a: usize, b: usize| joints[a].distance(joints[b]);
    let arm = ARMS
        .iter()
        .map(|[s, e, w]| dist(*s, *e) + dist(*e, *w))
        .sum::<f64>()
        / 2.0;
    Ok(Measurements {
        height: 100.0 * (max_y - min_y),
        chest: 100.0 * chest,
        waist: 100.0 * waist,
        hip: 100.0 * hip,
        inseam: 100.0 * (crotch_y - min_y),
        arm_length: 100.0 * arm,
    })
}

/// Measures `model` at shape `betas` in its rest pose (θ = 0), the pose-free shape measurements.
pub fn measure_shape(model: &Model, betas: &Betas) -> Result<Measurements, SmplError> {
    let out = model.forward(&BodyParams::shaped(model, betas.clone()), Skinning::Lbs)?;
    measure(&out.vertices, &model.faces, &out.joints)
}

/// `pick` (min or max) of the girths at [`SEARCH_SLICES`] heights from `lo` to `hi`, over the
/// slices that have a torso contour.
fn search(
    lo: f64,
    hi: f64,
    girth_at: &impl Fn(f64) -> Option<f64>,
    pick: fn(f64, f64) -> f64,
) -> Option<f64> {
    (0..SEARCH_SLICES)
        .filter_map(|i| girth_at(lo + (hi - lo) * i as f64 / (SEARCH_SLICES - 1) as f64))
        .reduce(pick)
}

/// Height of the crotch: the lowest vertex below the pelvis near the midsagittal plane.
fn crotch_height(verts: &[DVec3], joints: &[DVec3]) -> Option<f64> {
    let p = joints[PELVIS];
    let hips = joints[L_HIP] - joints[R_HIP];
    let (lx, lz) = (hips.x, hips.z);
    let norm = lx.hypot(lz);
    if norm == 0.0 {
        return None;
    }
    let (lx, lz) = (lx / norm, lz / norm);
    verts
        .iter()
        .filter(|v| {
            let (dx, dz) = (v.x - p.x, v.z - p.z);
            v.y < p.y
                && (dx * lx + dz * lz).abs() < MIDLINE_HALF_WIDTH
                && (dz * lx - dx * lz).abs() < MIDLINE_HALF_DEPTH
        })
        .map(|v| v.y)
        .reduce(f64::min)
}

/// Perimeter of the convex hull of the largest contour of the slice `y = h` whose hull
/// contains `axis` (x, z); None when no contour surrounds it.
pub fn torso_girth(verts: &[DVec3], faces: &[[u32; 3]], h: f64, axis: [f64; 2]) -> Option<f64> {
    contours(verts, faces, h)
        .into_iter()
        .map(|points| convex_hull(&points))
        .filter(|hull| hull_contains(hull, axis))
        .map(|hull| perimeter(&hull))
        .reduce(f64::max)
}

/// The slice of the mesh by the plane `y = h` as connected contours of (x, z) points, one
/// point per crossed edge (vertices exactly on the plane count as above it).
pub fn contours(verts: &[DVec3], faces: &[[u32; 3]], h: f64) -> Vec<Vec<[f64; 2]>> {
    let mut edge_ids: HashMap<(u32, u32), usize> = HashMap::new();
    let mut points: Vec<[f64; 2]> = Vec::new();
    let mut parent: Vec<usize> = Vec::new();
    let above = |i: u32| verts[i as usize].y >= h;
    for f in faces {
        let mut ends = [0usize; 2];
        let mut n = 0;
        for k in 0..3 {
            let (a, b) = (f[k], f[(k + 1) % 3]);
            if above(a) == above(b) || n == 2 {
                continue;
            }
            let key = (a.min(b), a.max(b));
            let id = *edge_ids.entry(key).or_insert_with(|| {
                let (p, q) = (verts[key.0 as usize], verts[key.1 as usize]);
                let s = (h - p.y) / (q.y - p.y);
                points.push([p.x + s * (q.x - p.x), p.z + s * (q.z - p.z)]);
                parent.push(points.len() - 1);
                points.len() - 1
            });
            ends[n] = id;
            n += 1;
        }
        if n == 2 {
            let (ra, rb) = (root(&mut parent, ends[0]), root(&mut parent, ends[1]));
            parent[ra] = rb;
        }
    }
    let mut groups: HashMap<usize, Vec<[f64; 2]>> = HashMap::new();
    for (i, &p) in points.iter().enumerate() {
        let r = root(&mut parent, i);
        groups.entry(r).or_default().push(p);
    }
    groups.into_values().collect()
}

/// Union-find root with path halving.
fn root(parent: &mut [usize], mut i: usize) -> usize {
    while parent[i] != i {
        parent[i] = parent[parent[i]];
        i = parent[i];
    }
    i
}

/// Convex hull (Andrew's monotone chain), counter-clockwise, without collinear points.
pub fn convex_hull(points: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut p = points.to_vec();
    p.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut hull: Vec<[f64; 2]> = Vec::with_capacity(2 * p.len());
    // lower chain left to right, then upper chain right to left
    let mut chain = |points: &mut dyn Iterator<Item = &[f64; 2]>| {
        let start = hull.len();
        for &q in points {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0.0
            {
                hull.pop();
            }
            hull.push(q);
        }
        hull.pop();
    };
    chain(&mut p.iter());
    chain(&mut p.iter().rev());
    hull
}

/// Whether the point lies inside (or on) the counter-clockwise convex polygon `hull`.
fn hull_contains(hull: &[[f64; 2]], q: [f64; 2]) -> bool {
    hull.len() >= 3
        && (0..hull.len()).all(|i| {
            let (a, b) = (hull[i], hull[(i + 1) % hull.len()]);
            (b[0] - a[0]) * (q[1] - a[1]) - (b[1] - a[1]) * (q[0] - a[0]) >= 0.0
        })
}

/// Perimeter of a closed polygon.
fn perimeter(poly: &[[f64; 2]]) -> f64 {
    (0..poly.len())
        .map(|i| {
            let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
            (b[0] - a[0]).hypot(b[1] - a[1])
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A closed prism of radii (rx, rz) around (cx, cz), `n` sides, from y = y0 to y1.
    fn prism(n: usize, r: [f64; 2], c: [f64; 2], y: [f64; 2]) -> (Vec<DVec3>, Vec<[u32; 3]>) {
        let mut v = Vec::new();
        for &yy in &y {
            for i in 0..n {
                let a = 2.0 * std::f64::consts::PI * i as f64 / n as f64;
                v.push(DVec3::new(c[0] + r[0] * a.cos(), yy, c[1] + r[1] * a.sin()));
            }
        }
        v.push(DVec3::new(c[0], y[0], c[1]));
        v.push(DVec3::new(c[0], y[1], c[1]));
        let n32 = n as u32;
        let (bot, top) = (2 * n32, 2 * n32 + 1);
        let mut f = Vec::new();
        for i in 0..n32 {
            let j = (i + 1) % n32;
            f.push([i, j, n32 + i]);
            f.push([j, n32 + j, n32 + i]);
            f.push([bot, j, i]);
            f.push([top, n32 + i, n32 + j]);
        }
        (v, f)
    }

    /// UV ellipsoid with semi-axes (a, b, c) along x, y, z: `rings` latitude rings, `n` sides.
    fn ellipsoid(n: usize, rings: usize, r: DVec3) -> (Vec<DVec3>, Vec<[u32; 3]>) {
        let mut v = vec![DVec3::new(0.0, -r.y, 0.0)];
        for k in 1..rings {
            let lat = std::f64::consts::PI * (k as f64 / rings as f64 - 0.5);
            for i in 0..n {
                let a = 2.0 * std::f64::consts::PI * i as f64 / n as f64;
                v.push(DVec3::new(
                    r.x * lat.cos() * a.cos(),
                    r.y * lat.sin(),
                    r.z * lat.cos() * a.sin(),
                ));
            }
        }
        v.push(DVec3::new(0.0, r.y, 0.0));
        let id = |k: usize, i: usize| (1 + (k - 1) * n + i % n) as u32;
        let top = (v.len() - 1) as u32;
        let mut f = Vec::new();
        for i in 0..n {
            f.push([0, id(1, i + 1), id(1, i)]);
            f.push([top, id(rings - 1, i), id(rings - 1, i + 1)]);
            for k in 1..rings - 1 {
                f.push([id(k, i), id(k, i + 1), id(k + 1, i)]);
                f.push([id(k, i + 1), id(k + 1, i + 1), id(k + 1, i)]);
            }
        }
        (v, f)
    }

    #[test]
    fn prism_slice_is_the_polygon_and_a_side_arm_is_ignored() {
        let n = 48;
        let r = 0.15;
        let (mut v, mut f) = prism(n, [r, r], [0.0, 0.0], [0.0, 1.0]);
        // an "arm": a thinner prism beside the torso, cut by the same plane
        let (av, af) = prism(12, [0.04, 0.04], [0.3, 0.0], [0.2, 0.8]);
        let base = v.len() as u32;
        v.extend(av);
        f.extend(af.iter().map(|t| t.map(|i| i + base)));
        let want = 2.0 * n as f64 * r * (std::f64::consts::PI / n as f64).sin();
        let got = torso_girth(&v, &f, 0.5, [0.0, 0.0]).unwrap();
        assert!((got - want).abs() < 1e-12, "{got} vs {want}");
        assert_eq!(contours(&v, &f, 0.5).len(), 2);
        assert!(torso_girth(&v, &f, 0.5, [0.6, 0.0]).is_none());
    }

    /// The equator of a finely tessellated ellipsoid: Ramanujan's perimeter of the ellipse.
    #[test]
    fn ellipsoid_equator_matches_ramanujan() {
        let (a, c) = (0.17, 0.11);
        let (v, f) = ellipsoid(720, 41, DVec3::new(a, 0.3, c));
        // rings 20 and 21 of 41 lie at latitudes ∓π/82, so the slice at y = 0 is the ellipse
        // scaled by cos(π/82) (sampled by a 720-gon)
        let got = torso_girth(&v, &f, 0.0, [0.0, 0.0]).unwrap();
        let got = got / (std::f64::consts::PI / 82.0).cos();
        let h = ((a - c) / (a + c)).powi(2);
        let ramanujan =
            std::f64::consts::PI * (a + c) * (1.0 + 3.0 * h / (10.0 + (4.0 - 3.0 * h).sqrt()));
        assert!((got / ramanujan - 1.0).abs() < 1e-4, "{got} vs {ramanujan}");
    }

    fn default_body(betas: &[f64], pose: &[f64]) -> (Model, crate::Output) {
        let model = Model::load("default").unwrap();
        let mut b = vec![0.0; model.num_betas];
        b[..betas.len()].copy_from_slice(betas);
        let mut p = vec![0.0; 3 * model.num_joints()];
        p[..pose.len()].copy_from_slice(pose);
        let out = model
            .forward(&BodyParams::new(b, p, DVec3::ZERO), Skinning::Lbs)
            .unwrap();
        (model, out)
    }

    #[test]
    fn default_model_measurements_are_plausible() {
        let (model, out) = default_body(&[], &[]);
        let m = measure(&out.vertices, &model.faces, &out.joints).unwrap();
        println!("{m:?}");
        let ok = |v: f64, lo: f64, hi: f64| (lo..hi).contains(&v);
        assert!(ok(m.height, 160.0, 180.0), "{m:?}");
        assert!(ok(m.chest, 75.0, 115.0), "{m:?}");
        assert!(ok(m.waist, 60.0, 100.0), "{m:?}");
        assert!(ok(m.hip, 80.0, 120.0), "{m:?}");
        assert!(m.waist < m.chest && m.waist < m.hip, "{m:?}");
        assert!(ok(m.inseam, 65.0, 90.0), "{m:?}");
        assert!(ok(m.arm_length, 45.0, 70.0), "{m:?}");
        assert_eq!(
            measure_shape(&model, &Betas::zeros(model.num_betas)).unwrap(),
            m
        );
    }

    /// The same body turned about the vertical and moved measures the same.
    #[test]
    fn measurements_ignore_yaw_and_translation() {
        let (model, out) = default_body(&[0.8, -0.5, 0.3], &[]);
        let m = measure(&out.vertices, &model.faces, &out.joints).unwrap();
        let (s, c) = 0.7f64.sin_cos();
        let t = DVec3::new(0.4, -1.2, 2.5);
        let move_ = |p: &DVec3| DVec3::new(c * p.x + s * p.z, p.y, -s * p.x + c * p.z) + t;
        let v: Vec<_> = out.vertices.iter().map(move_).collect();
        let j: Vec<_> = out.joints.iter().map(move_).collect();
        let n = measure(&v, &model.faces, &j).unwrap();
        for (a, b) in m.values().iter().zip(n.values()) {
            assert!((a - b).abs() < 1e-6, "{m:?} vs {n:?}");
        }
    }

    #[test]
    fn bad_input_is_reported() {
        let (model, out) = default_body(&[], &[]);
        let err = measure(&out.vertices, &model.faces, &out.joints[..10]).unwrap_err();
        assert!(err.to_string().contains("joints"), "{err}");
        let mut v = out.vertices.clone();
        v[5].y = f64::NAN;
        assert!(measure(&v, &model.faces, &out.joints).is_err());
    }
}
