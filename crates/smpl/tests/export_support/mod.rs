//! A small synthetic SMPL-layout body for the export tests: the 24-joint SMPL tree, a ring of
//! vertices at each joint and mid-bone, pseudo-random shape and pose blend shapes, and
//! distance-based skin weights with at most `max_influences` joints per vertex.

#![allow(dead_code)] // each test file uses a different part

use bodykit_smpl::export::{GltfDocument, GltfOptions, Motion};
use bodykit_smpl::{Betas, BodyParams, Gender, Model, Skinning};
use glam::{DQuat, DVec3};
use std::path::Path;

use bodykit_autodiff::random::SplitMix64;
use bodykit_smpl::joints::{self, NAMES, PARENTS};

/// Rough SMPL rest joint locations (metres, y up, facing +z).
const JOINTS: [DVec3; 24] = [
    DVec3::new(0.0, 0.93, 0.0),
    DVec3::new(0.06, 0.84, 0.0),
    DVec3::new(-0.06, 0.84, 0.0),
    DVec3::new(0.0, 1.04, -0.02),
    DVec3::new(0.1, 0.47, 0.0),
    DVec3::new(-0.1, 0.47, 0.0),
    DVec3::new(0.0, 1.17, 0.0),
    DVec3::new(0.09, 0.07, -0.03),
    DVec3::new(-0.09, 0.07, -0.03),
    DVec3::new(0.0, 1.23, 0.02),
    DVec3::new(0.11, 0.02, 0.09),
    DVec3::new(-0.11, 0.02, 0.09),
    DVec3::new(0.0, 1.45, -0.01),
    DVec3::new(0.07, 1.38, 0.0),
    DVec3::new(-0.07, 1.38, 0.0),
    DVec3::new(0.0, 1.56, 0.04),
    DVec3::new(0.17, 1.41, -0.01),
    DVec3::new(-0.17, 1.41, -0.01),
    DVec3::new(0.43, 1.39, -0.03),
    DVec3::new(-0.43, 1.39, -0.03),
    DVec3::new(0.68, 1.40, -0.02),
    DVec3::new(-0.68, 1.40, -0.02),
    DVec3::new(0.77, 1.39, -0.03),
    DVec3::new(-0.77, 1.39, -0.03),
];

/// Frame rate and length of the glTF tests' motions.
pub const FPS: f64 = 30.0;
pub const FRAMES: usize = 8;

const RING: usize = 6;
const RADIUS: f64 = 0.04;

/// A vertex of the head's ring and one of the left foot's.
pub const HEAD_VERTEX: usize = joints::HEAD * RING;
pub const FOOT_VERTEX: usize = joints::LEFT_FOOT * RING;

/// The synthetic body. `posedir_scale` 0 gives a model without pose correctives.
pub fn model(max_influences: usize, posedir_scale: f64) -> Model {
    let mut rng = SplitMix64::new(7);
    let k = JOINTS.len();
    // Ring centres: one per joint, then one half-way along each bone.
    let mut centres: Vec<(DVec3, DVec3)> = (0..k).map(|j| (JOINTS[j], bone_direction(j))).collect();
    for j in 1..k {
        let p = PARENTS[j].unwrap();
        let mid = JOINTS[p] + 0.5 * (JOINTS[j] - JOINTS[p]);
        centres.push((mid, bone_direction(j)));
    }
    let v_template: Vec<DVec3> = centres.iter().flat_map(|&(c, d)| ring(c, d)).collect();
    let n = v_template.len();
    let mut faces = Vec::new();
    for (j, parent) in PARENTS.iter().enumerate().skip(1) {
        let mid = k + j - 1;
        strip(&mut faces, parent.unwrap(), mid);
        strip(&mut faces, mid, j);
    }
    let j_regressor = (0..k)
        .map(|j| {
            (0..RING)
                .map(|i| ((j * RING + i) as u32, 1.0 / RING as f64))
                .collect()
        })
        .collect();
    let weights = skin_weights(&v_template, max_influences);
    let num_betas = 10;
    let shapedirs = (0..3 * n * num_betas)
        .map(|_| 0.02 * rng.range(-1.0, 1.0))
        .collect();
    let posedirs = (0..3 * n * 9 * (k - 1))
        .map(|_| posedir_scale * rng.range(-1.0, 1.0))
        .collect();
    Model::new(Model {
        v_template,
        faces,
        shapedirs,
        num_betas,
        posedirs,
        j_regressor,
        weights,
        parents: PARENTS.to_vec(),
        joint_names: NAMES.iter().map(|s| s.to_string()).collect(),
        gender: Gender::Neutral,
        source: "synthetic export test body".into(),
        family: Default::default(),
    })
    .expect("synthetic model is valid")
}

/// A smooth test motion: `frames` poses with every joint rotating, large root rotation
/// and translation, so each frame exercises the whole skeleton.
pub fn motion(frames: usize) -> TestMotion {
    let mut rng = SplitMix64::new(11);
    let betas: Betas = (0..10).map(|_| 1.5 * rng.range(-1.0, 1.0)).collect();
    let phase: Vec<f64> = (0..72).map(|_| 3.0 * rng.range(-1.0, 1.0)).collect();
    let amplitude: Vec<f64> = (0..72).map(|_| 0.8 * rng.range(-1.0, 1.0)).collect();
    let mut poses = Vec::with_capacity(72 * frames);
    let mut trans = Vec::with_capacity(frames);
    for t in 0..frames {
        let s = t as f64 * 0.35;
        poses.extend((0..72).map(|i| {
            amplitude[i] * (s + phase[i]).sin() + if i < 3 { 1.2 * (0.5 * s).cos() } else { 0.0 }
        }));
        trans.push(DVec3::new(0.3 * s.sin(), 0.05 * s, -0.2 * s.cos()));
    }
    (betas, poses, trans)
}

/// Unit direction of the bone into joint `j` (y for the root).
fn bone_direction(j: usize) -> DVec3 {
    if j == 0 {
        return DVec3::Y;
    }
    let p = PARENTS[j].unwrap();
    normalize(JOINTS[j] - JOINTS[p])
}

/// `RING` vertices on a circle of `RADIUS` around `centre`, perpendicular to `dir`.
fn ring(centre: DVec3, dir: DVec3) -> Vec<DVec3> {
    let helper = if dir.y.abs() < 0.9 {
        DVec3::Y
    } else {
        DVec3::X
    };
    let u = normalize(dir.cross(helper));
    let w = dir.cross(u);
    (0..RING)
        .map(|i| {
            let a = 2.0 * std::f64::consts::PI * i as f64 / RING as f64;
            let (s, c) = a.sin_cos();
            centre + RADIUS * (c * u + s * w)
        })
        .collect()
}

/// Quad strip between rings `a` and `b`, two triangles per quad.
fn strip(faces: &mut Vec<[u32; 3]>, a: usize, b: usize) {
    for i in 0..RING {
        let i1 = (i + 1) % RING;
        let (a0, a1) = ((a * RING + i) as u32, (a * RING + i1) as u32);
        let (b0, b1) = ((b * RING + i) as u32, (b * RING + i1) as u32);
        faces.push([a0, b0, b1]);
        faces.push([a0, b1, a1]);
    }
}

/// Weights ∝ exp(−d²/σ²) to the joints, the `max_influences` nearest kept, normalised.
fn skin_weights(vertices: &[DVec3], max_influences: usize) -> Vec<f64> {
    let k = JOINTS.len();
    let mut weights = Vec::with_capacity(vertices.len() * k);
    for v in vertices {
        let raw: Vec<f64> = JOINTS
            .iter()
            .map(|j| (-v.distance_squared(*j) / 0.02).exp())
            .collect();
        let mut order: Vec<usize> = (0..k).collect();
        order.sort_by(|&a, &b| raw[b].total_cmp(&raw[a]));
        let mut row = vec![0.0; k];
        for &j in &order[..max_influences] {
            row[j] = raw[j];
        }
        let total: f64 = row.iter().sum();
        weights.extend(row.iter().map(|w| w / total));
    }
    weights
}

/// `a / |a|` (divided, not multiplied by the reciprocal as glam's `normalize` is, so the
/// body is the one the tests were written against).
fn normalize(a: DVec3) -> DVec3 {
    a / a.length()
}

/// The test motion of [`motion`], as `(betas, poses, trans)`.
pub type TestMotion = (Betas, Vec<f64>, Vec<DVec3>);

/// [`motion`]`(frames)` exported by `GltfDocument::animated` at `fps` with default options:
/// the document and the motion it animates.
pub fn animated(model: &Model, frames: usize, fps: f64) -> (GltfDocument, TestMotion) {
    let (betas, poses, trans) = motion(frames);
    let m = Motion {
        betas: &betas,
        poses: &poses,
        trans: &trans,
        fps,
    };
    let doc = GltfDocument::animated(model, &m, &GltfOptions::default()).unwrap();
    (doc, (betas, poses, trans))
}

/// The test motion of a standing body (root turning about its up axis and tilting a little)
/// carried into a Z-up world: root rotation and translation turned by +90° about x, so the
/// body's +Y becomes +Z.
pub fn z_up_motion(frames: usize) -> TestMotion {
    let (betas, mut poses, trans) = motion(frames);
    let turn = DQuat::from_rotation_x(std::f64::consts::FRAC_PI_2);
    for (t, pose) in poses.chunks_exact_mut(72).enumerate() {
        let s = t as f64 * 0.35;
        let root =
            turn * DQuat::from_rotation_y(2.0 * s.sin()) * DQuat::from_rotation_x(0.3 * s.cos());
        pose[..3].copy_from_slice(&root.to_scaled_axis().to_array());
    }
    let trans = trans.iter().map(|&t| turn * t).collect();
    (betas, poses, trans)
}

/// The test body with each pose blend shape confined to the vertices its joint skins (as a
/// trained model's correctives mostly are), so most rows of every morph target are zero.
pub fn localised_model() -> Model {
    let mut model = model(4, 0.01);
    let (k, features) = (model.num_joints(), model.num_pose_features());
    for v in 0..model.num_vertices() {
        for m in 0..features {
            if model.weights[v * k + 1 + m / 9] == 0.0 {
                for c in 0..3 {
                    model.posedirs[(3 * v + c) * features + m] = 0.0;
                }
            }
        }
    }
    model
}

/// A fresh empty directory for one test's files, removed when dropped.
pub fn scratch(name: &str) -> tempfile::TempDir {
    tempfile::Builder::new()
        .prefix(&format!("bodykit-export-{name}-"))
        .tempdir()
        .unwrap()
}

/// The vertices of frame `t` of a motion posed by `model`'s forward pass (LBS).
pub fn posed(
    model: &Model,
    (betas, poses, trans): (&[f64], &[f64], &[DVec3]),
    t: usize,
) -> Vec<DVec3> {
    let pose = &poses[72 * t..72 * (t + 1)];
    model
        .forward(
            &BodyParams::new(betas.to_vec(), pose.to_vec(), trans[t]),
            Skinning::Lbs,
        )
        .unwrap()
        .vertices
}

/// The vertices of an OBJ file: its `v x y z` lines, parsed as f64.
pub fn read_obj(path: &Path) -> Vec<DVec3> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .filter_map(|line| line.strip_prefix("v "))
        .map(|xyz| {
            let c: Vec<f64> = xyz.split_whitespace().map(|x| x.parse().unwrap()).collect();
            DVec3::from_slice(&c)
        })
        .collect()
}
