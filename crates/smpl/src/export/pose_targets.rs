//! Pose blend shapes B_P(θ) = Σ_m c_m(θ) P_m (thesis eq 5.9) as glTF morph targets.
//!
//! A pose feature c_m is an entry of R_k(θ) − I, so it lies in [−2, 0] on the diagonal and in
//! [−1, 1] off it. Morph weights must stay in [0, 1] (Blender clamps shape-key values there),
//! so each feature gets one target per sign it can take, scaled by its range: a diagonal
//! feature one target −2·P_m with weight −c_m/2, an off-diagonal feature the pair ±P_m with
//! weights max(±c_m, 0). Features whose blend shape is all zero get no target at all.

use crate::Model;

/// One morph target: the pose blend shape of `feature`, multiplied by `scale`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseTarget {
    /// Index m of the pose feature, 0..9(K−1).
    pub feature: usize,
    /// Signed factor of the displacement; the weight is c_m / scale clamped to [0, 1].
    pub scale: f64,
}

impl PoseTarget {
    /// This target's morph weight for pose feature value `c`.
    pub fn weight(&self, c: f64) -> f32 {
        (c / self.scale).clamp(0.0, 1.0) as f32
    }
}

/// The morph targets that reproduce a model's pose blend shapes.
#[derive(Debug, Clone, PartialEq)]
pub struct PoseTargets {
    /// One or two targets per nonzero pose blend shape, in feature order.
    pub targets: Vec<PoseTarget>,
}

impl PoseTargets {
    /// Targets for every pose feature of `model` whose blend shape is not all zero.
    pub fn new(model: &Model) -> PoseTargets {
        let features = model.num_pose_features();
        let nonzero = |m: usize| {
            (0..3 * model.num_vertices()).any(|row| model.posedirs[row * features + m] != 0.0)
        };
        let targets = (0..features)
            .filter(|&m| nonzero(m))
            .flat_map(|m| {
                let scales: &[f64] = if is_diagonal(m) {
                    &[-2.0]
                } else {
                    &[1.0, -1.0]
                };
                scales
                    .iter()
                    .map(move |&scale| PoseTarget { feature: m, scale })
            })
            .collect();
        PoseTargets { targets }
    }

    /// Number of morph targets.
    pub fn len(&self) -> usize {
        self.targets.len()
    }

    /// Whether the model has no pose correctives to export.
    pub fn is_empty(&self) -> bool {
        self.targets.is_empty()
    }

    /// Per-vertex displacements of `target` (N).
    pub fn displacements(&self, model: &Model, target: &PoseTarget) -> Vec<[f32; 3]> {
        let features = model.num_pose_features();
        let d = |v: usize, c: usize| {
            (target.scale * model.posedirs[(3 * v + c) * features + target.feature]) as f32
        };
        (0..model.num_vertices())
            .map(|v| [d(v, 0), d(v, 1), d(v, 2)])
            .collect()
    }

    /// Morph weights of all targets for one frame's pose features (9(K−1) values).
    pub fn weights<'a>(&'a self, features: &'a [f64]) -> impl Iterator<Item = f32> + 'a {
        self.targets.iter().map(|t| t.weight(features[t.feature]))
    }

    /// Readable target names, `<joint>_R<row><col>` plus the sign carried: `+` or `-`.
    pub fn names(&self, model: &Model) -> Vec<String> {
        self.targets
            .iter()
            .map(|t| {
                let joint = &model.joint_names[1 + t.feature / 9];
                let (row, col) = ((t.feature % 9) / 3, t.feature % 3);
                let sign = if t.scale > 0.0 { '+' } else { '-' };
                format!("{joint}_R{row}{col}{sign}")
            })
            .collect()
    }
}

/// Whether pose feature `m` is a diagonal entry of its joint's R − I.
fn is_diagonal(m: usize) -> bool {
    let entry = m % 9;
    entry / 3 == entry % 3
}
