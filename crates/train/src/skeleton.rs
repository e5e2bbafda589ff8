//! The SMPL 24-joint skeleton on the MakeHuman mesh: names, tree, the game_engine bones merged into
//! each joint and the joint cube at its centre (FORMAT.md, "SMPL-style 24-joint mapping").

use crate::error::{Result, TrainError};
use crate::makehuman::BoneWeights;

/// Number of SMPL joints.
pub const NUM_JOINTS: usize = 24;

/// SMPL joint names in SMPL order.
pub const JOINT_NAMES: [&str; NUM_JOINTS] = [
    "pelvis",
    "L_hip",
    "R_hip",
    "spine1",
    "L_knee",
    "R_knee",
    "spine2",
    "L_ankle",
    "R_ankle",
    "spine3",
    "L_foot",
    "R_foot",
    "neck",
    "L_collar",
    "R_collar",
    "head",
    "L_shoulder",
    "R_shoulder",
    "L_elbow",
    "R_elbow",
    "L_wrist",
    "R_wrist",
    "L_hand",
    "R_hand",
];

/// SMPL kinematic tree: parent of each joint (root = None), parents precede children.
pub const PARENTS: [Option<usize>; NUM_JOINTS] = [
    None,
    Some(0),
    Some(0),
    Some(0),
    Some(1),
    Some(2),
    Some(3),
    Some(4),
    Some(5),
    Some(6),
    Some(7),
    Some(8),
    Some(9),
    Some(9),
    Some(9),
    Some(12),
    Some(13),
    Some(14),
    Some(16),
    Some(17),
    Some(18),
    Some(19),
    Some(20),
    Some(21),
];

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
        "Root" | "pelvis" => Some(0),
        "spine_01" => Some(3),
        "spine_02" => Some(6),
        "spine_03" => Some(9),
        "neck_01" => Some(12),
        "head" => Some(15),
        _ if FINGERS.iter().any(|f| bone.starts_with(f)) => paired(22),
        _ => match stem {
            "thigh" => paired(1),
            "calf" => paired(4),
            "foot" => paired(7),
            "ball" => paired(10),
            "clavicle" => paired(13),
            "upperarm" => paired(16),
            "lowerarm" => paired(18),
            "hand" => paired(20),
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
