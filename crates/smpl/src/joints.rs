//! SMPL's 24-joint skeleton, the one list every crate uses: joint indices as named constants,
//! names (smplx's spelling), the kinematic tree and the left–right mirror.

/// Number of SMPL body joints.
pub const NUM_JOINTS: usize = 24;

/// Index of `pelvis`.
pub const PELVIS: usize = 0;
/// Index of `left_hip`.
pub const LEFT_HIP: usize = 1;
/// Index of `right_hip`.
pub const RIGHT_HIP: usize = 2;
/// Index of `spine1`.
pub const SPINE1: usize = 3;
/// Index of `left_knee`.
pub const LEFT_KNEE: usize = 4;
/// Index of `right_knee`.
pub const RIGHT_KNEE: usize = 5;
/// Index of `spine2`.
pub const SPINE2: usize = 6;
/// Index of `left_ankle`.
pub const LEFT_ANKLE: usize = 7;
/// Index of `right_ankle`.
pub const RIGHT_ANKLE: usize = 8;
/// Index of `spine3`.
pub const SPINE3: usize = 9;
/// Index of `left_foot`.
pub const LEFT_FOOT: usize = 10;
/// Index of `right_foot`.
pub const RIGHT_FOOT: usize = 11;
/// Index of `neck`.
pub const NECK: usize = 12;
/// Index of `left_collar`.
pub const LEFT_COLLAR: usize = 13;
/// Index of `right_collar`.
pub const RIGHT_COLLAR: usize = 14;
/// Index of `head`.
pub const HEAD: usize = 15;
/// Index of `left_shoulder`.
pub const LEFT_SHOULDER: usize = 16;
/// Index of `right_shoulder`.
pub const RIGHT_SHOULDER: usize = 17;
/// Index of `left_elbow`.
pub const LEFT_ELBOW: usize = 18;
/// Index of `right_elbow`.
pub const RIGHT_ELBOW: usize = 19;
/// Index of `left_wrist`.
pub const LEFT_WRIST: usize = 20;
/// Index of `right_wrist`.
pub const RIGHT_WRIST: usize = 21;
/// Index of `left_hand`.
pub const LEFT_HAND: usize = 22;
/// Index of `right_hand`.
pub const RIGHT_HAND: usize = 23;

/// Joint names in index order, root first.
pub const NAMES: [&str; NUM_JOINTS] = [
    "pelvis",
    "left_hip",
    "right_hip",
    "spine1",
    "left_knee",
    "right_knee",
    "spine2",
    "left_ankle",
    "right_ankle",
    "spine3",
    "left_foot",
    "right_foot",
    "neck",
    "left_collar",
    "right_collar",
    "head",
    "left_shoulder",
    "right_shoulder",
    "left_elbow",
    "right_elbow",
    "left_wrist",
    "right_wrist",
    "left_hand",
    "right_hand",
];

/// Parent of each joint (the root has none); parents precede children.
pub const PARENTS: [Option<usize>; NUM_JOINTS] = [
    None,
    Some(PELVIS),
    Some(PELVIS),
    Some(PELVIS),
    Some(LEFT_HIP),
    Some(RIGHT_HIP),
    Some(SPINE1),
    Some(LEFT_KNEE),
    Some(RIGHT_KNEE),
    Some(SPINE2),
    Some(LEFT_ANKLE),
    Some(RIGHT_ANKLE),
    Some(SPINE3),
    Some(SPINE3),
    Some(SPINE3),
    Some(NECK),
    Some(LEFT_COLLAR),
    Some(RIGHT_COLLAR),
    Some(LEFT_SHOULDER),
    Some(RIGHT_SHOULDER),
    Some(LEFT_ELBOW),
    Some(RIGHT_ELBOW),
    Some(LEFT_WRIST),
    Some(RIGHT_WRIST),
];

/// The mirror image of joint `j` (left ↔ right; midline joints map to themselves).
pub fn mirror(j: usize) -> usize {
    match NAMES.get(j) {
        Some(n) if n.starts_with("left_") => j + 1,
        Some(n) if n.starts_with("right_") => j - 1,
        _ => j,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mirror_swaps_sides_and_keeps_the_tree() {
        for j in 0..NUM_JOINTS {
            let m = mirror(j);
            assert_eq!(mirror(m), j);
            let name = NAMES[j].replace("left_", "right_");
            if name != NAMES[j] {
                assert_eq!(NAMES[m], name);
            }
            assert_eq!(PARENTS[m].map(mirror), PARENTS[j], "{}", NAMES[j]);
        }
        assert_eq!(NAMES[HEAD], "head");
        assert!((1..NUM_JOINTS).all(|j| PARENTS[j].is_some_and(|p| p < j)));
    }
}
