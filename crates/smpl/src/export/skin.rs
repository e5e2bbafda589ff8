//! The skin of one subject as glTF stores it: the bind pose (shaped rest mesh and rest joints)
//! and at most four renormalised joint influences per vertex.

use glam::DVec3;

use crate::{Betas, BodyParams, Model, Skinning};

use super::ExportError;

/// Influences per vertex that glTF's `JOINTS_0`/`WEIGHTS_0` (and game engines) take.
pub const MAX_INFLUENCES: usize = 4;

/// Bind pose and skin weights of one subject.
#[derive(Debug, Clone)]
pub struct Skin {
    /// The shaped rest mesh T̄ + B_S(β), N vertices: the mesh glTF skins.
    pub rest_vertices: Vec<DVec3>,
    /// Rest joint locations J(β), K of them.
    pub rest_joints: Vec<DVec3>,
    /// Joint indices of each vertex's influences, strongest first; unused slots hold joint 0.
    pub joints: Vec<[u16; MAX_INFLUENCES]>,
    /// Weights of those influences, summing to 1 in f32; unused slots hold 0.
    pub weights: Vec<[f32; MAX_INFLUENCES]>,
    /// Largest blend weight dropped by the influence limit (0 when every vertex fits).
    pub max_dropped_weight: f64,
}

impl Skin {
    /// The skin of `model` shaped by `betas`: the zero-pose forward pass gives the bind pose.
    pub fn new(model: &Model, betas: &Betas) -> Result<Skin, ExportError> {
        let k = model.num_joints();
        if k > usize::from(u16::MAX) + 1 {
            return Err(ExportError::input(
                "joints",
                format!("{k} joints do not fit glTF's 16-bit joint indices"),
            ));
        }
        let rest = model.forward(&BodyParams::shaped(model, betas.clone()), Skinning::Lbs)?;
        let mut max_dropped_weight = 0.0f64;
        let (joints, weights) = model
            .weights
            .chunks_exact(k)
            .map(|row| {
                let (joints, weights, dropped) = limit_influences(row);
                max_dropped_weight = max_dropped_weight.max(dropped);
                (joints, weights)
            })
            .unzip();
        Ok(Skin {
            rest_vertices: rest.vertices,
            rest_joints: rest.joints,
            joints,
            weights,
            max_dropped_weight,
        })
    }
}

/// Keeps the four largest positive weights of one vertex's row (ties: lower joint first),
/// renormalises them to sum to 1 in f32, and returns the largest dropped weight magnitude.
pub fn limit_influences(row: &[f64]) -> ([u16; MAX_INFLUENCES], [f32; MAX_INFLUENCES], f64) {
    let mut order: Vec<usize> = (0..row.len()).collect();
    order.sort_by(|&a, &b| row[b].total_cmp(&row[a]).then(a.cmp(&b)));
    let kept: Vec<usize> = order
        .iter()
        .copied()
        .take(MAX_INFLUENCES)
        .filter(|&j| row[j] > 0.0)
        .collect();
    let dropped = order
        .iter()
        .filter(|j| !kept.contains(j))
        .map(|&j| row[j].abs())
        .fold(0.0, f64::max);
    let total: f64 = kept.iter().map(|&j| row[j]).sum();
    let mut joints = [0u16; MAX_INFLUENCES];
    let mut weights = [0f32; MAX_INFLUENCES];
    for (slot, &j) in kept.iter().enumerate() {
        joints[slot] = j as u16;
        weights[slot] = (row[j] / total) as f32;
    }
    // Put the f32 rounding residual on the strongest influence so the stored sum is 1.
    weights[0] = 1.0 - weights[1..].iter().sum::<f32>();
    (joints, weights, dropped)
}
