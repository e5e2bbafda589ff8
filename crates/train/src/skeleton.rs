//! The SMPL 24-joint skeleton on the MakeHuman mesh: names, tree, the game_engine bones merged into
//! each joint and the joint cube at its centre (FORMAT.md, "SMPL-style 24-joint mapping").

use crate::error::{Result, TrainError};
use crate::makehuman::BoneWeights;
use bodykit_smpl::joints::{self, NUM_JOINTS};

/// The MakeHuman joint cube whose centre is each SMPL joint.
pub const JOINT_CUBES: [&str; NUM_JOINTS] = [
    "joint-pelvis",
    "joint-l-upper-leg",
    "joint-r-upper-leg",
    "joint-spine-4",
    "joint-l-knee",
    "joint-r-knee",
    "joint-spine-3",
    "joint-l-ankle",
    "joint-r-ankle",
    "joint-spine-2",
    "joint-l-foot-1",
    "joint-r-foot-1",
    "joint-neck",
    "joint-l-clavicle",
    "joint-r-clavicle",
    "joint-head",
    "joint-l-shoulder",
    "joint-r-shoulder",
    "joint-l-elbow",
    "joint-r-elbow",
    "joint-l-hand",
    "joint-r-hand",
    "joint-l-finger-3-1",
    "joint-r-finger-3-1",
];

/// The SMPL joint a game_engine bone is merged into, or None for a bone the table does not name.
pub fn joint_of_bone(bone: &str) -> Option<usize> {
    const FINGERS: [&str; 5] = ["thumb_", "index_", "middle_", "ring_", "pinky_"];
    let side = |b: &str| match b.rsplit('_').next() {
        Some("l") => Some(0),
        Some("r") => Some(1),
        _ => None,
    };
    let paired = |left: usize| side(bone).map(|s| left + s);
    let stem = bone.rsplit_once('_').map_or(bone, |(s, _)| s);
    match bone {
        "Root" | "pelvis" => Some(joints::PELVIS),
        "spine_01" => Some(joints::SPINE1),
        "spine_02" => Some(joints::SPINE2),
        "spine_03" => Some(joints::SPINE3),
        "neck_01" => Some(joints::NECK),
        "head" => Some(joints::HEAD),
        _ if FINGERS.iter().any(|f| bone.starts_with(f)) => paired(joints::LEFT_HAND),
        _ => match stem {
            "thigh" => paired(joints::LEFT_HIP),
            "calf" => paired(joints::LEFT_KNEE),
            "foot" => paired(joints::LEFT_ANKLE),
            "ball" => paired(joints::LEFT_FOOT),
            "clavicle" => paired(joints::LEFT_COLLAR),
            "upperarm" => paired(joints::LEFT_SHOULDER),
            "lowerarm" => paired(joints::LEFT_ELBOW),
            "hand" => paired(joints::LEFT_WRIST),
            _ => None,
        },
    }
}

/// Merges per-bone weights into dense SMPL weights for vertices `0..num_vertices` ((N, 24) row-major),
/// keeps each vertex's `max_influences` largest joints and renormalises rows to sum to 1.
pub fn merge_weights(
    bw: &BoneWeights,
    num_vertices: usize,
    max_influences: usize,
) -> Result<Vec<f64>> {
    let mut w = vec![0.0; num_vertices * NUM_JOINTS];
    for (bone, entries) in &bw.bones {
        let j = joint_of_bone(bone).ok_or_else(|| {
            TrainError::malformed(
                &bw.path,
                None,
                format!("bone {bone:?} is not in the SMPL joint mapping"),
            )
        })?;
        for &(v, x) in entries.iter().filter(|(v, _)| (*v as usize) < num_vertices) {
            w[v as usize * NUM_JOINTS + j] += x;
        }
    }
    for (v, row) in w.chunks_exact_mut(NUM_JOINTS).enumerate() {
        let mut order: Vec<usize> = (0..NUM_JOINTS).collect();
        order.sort_by(|&a, &b| row[b].total_cmp(&row[a]).then(a.cmp(&b)));
        for &j in &order[max_influences.min(NUM_JOINTS)..] {
            row[j] = 0.0;
        }
        let sum: f64 = row.iter().sum();
        if sum <= 0.0 {
            return Err(TrainError::malformed(
                &bw.path,
                None,
                format!("body vertex {v} has no skin weight"),
            ));
        }
        row.iter_mut().for_each(|x| *x /= sum);
    }
    Ok(w)
}
