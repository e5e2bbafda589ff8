//! Eq 5.14's terms at one state of pose training, for the round reports and the coupled step's
//! acceptance test.

use bodykit_smpl::influences::Influences;
use bodykit_smpl::model::regress;
use bodykit_smpl::Model;
use glam::DVec3;
use rayon::prelude::*;

use super::mirror::mirrored;
use super::posing::Skin;
use super::subject::Priors;

/// The terms of Eq 5.14 (unweighted, except `total`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Energies {
    /// E_D (m²).
    pub data: f64,
    /// E_Y.
    pub symmetry: f64,
    /// E_J.
    pub joints: f64,
    /// E_P = ‖𝒫‖²_F.
    pub blend_shapes: f64,
    /// E_W = ‖𝒲 − 𝒲_I‖²_F.
    pub weights: f64,
    /// E_D + λ_Y E_Y + λ_J E_J + λ_P E_P + λ_W E_W.
    pub total: f64,
}

/// One registration: its target, its subject's index and its `[θ | t]`.
#[derive(Clone, Copy)]
pub struct Observed<'a> {
    /// The registration V_j, N vertices.
    pub target: &'a [DVec3],
    /// Index i of its subject in `State::templates` and `State::joints`.
    pub subject: usize,
    /// Its `[θ_j | t_j]`, 3K + 3 values.
    pub params: &'a [f64],
}

/// The state of the training that Eq 5.14 depends on.
pub struct State<'a> {
    /// Model whose `parents` define the kinematic tree.
    pub layout: &'a Model,
    /// 𝒲, dense (N, K).
    pub weights: &'a [f64],
    /// 𝒲_I, dense (N, K).
    pub initial_weights: &'a [f64],
    /// 𝒫, (3N, 9(K−1)) row-major.
    pub posedirs: &'a [f64],
    /// T̂_i per subject, N vertices each.
    pub templates: &'a [Vec<DVec3>],
    /// Ĵ_i per subject, K joints each.
    pub joints: &'a [Vec<DVec3>],
}

/// Evaluates every term; `lambda_p` and `lambda_w` weight E_P and E_W, `priors` the others.
pub fn energies(
    state: &State,
    registrations: &[Observed],
    priors: &Priors,
    lambda_p: f64,
    lambda_w: f64,
) -> Energies {
    let k = state.layout.num_joints();
    let influences = Influences::from_dense(state.weights, k);
    let skin = Skin {
        layout: state.layout,
        influences: &influences,
        posedirs: state.posedirs,
    };
    let data = data_term(&skin, state.templates, state.joints, registrations);
    let (symmetry, joints) = state
        .templates
        .iter()
        .zip(state.joints)
        .map(|(t, j)| subject_priors(t, j, priors))
        .fold((0.0, 0.0), |a, b| (a.0 + b.0, a.1 + b.1));
    let blend_shapes: f64 = state.posedirs.iter().map(|p| p * p).sum();
    let weights: f64 = state
        .weights
        .iter()
        .zip(state.initial_weights)
        .map(|(a, b)| (a - b).powi(2))
        .sum();
    Energies {
        data,
        symmetry,
        joints,
        blend_shapes,
        weights,
        total: data
            + priors.lambda_y * symmetry
            + priors.lambda_j * joints
            + lambda_p * blend_shapes
            + lambda_w * weights,
    }
}

/// E_D: the registrations against their subjects' posed templates.
pub fn data_term(
    skin: &Skin,
    templates: &[Vec<DVec3>],
    joints: &[Vec<DVec3>],
    registrations: &[Observed],
) -> f64 {
    registrations
        .par_iter()
        .map(|r| {
            let x = r.params;
            let k3 = x.len() - 3;
            let y = skin
                .pose(
                    &templates[r.subject],
                    &joints[r.subject],
                    &x[..k3],
                    DVec3::from_slice(&x[k3..]),
                )
                .vertices;
            squared_distance(&y, r.target)
        })
        .sum()
}

/// One subject's unweighted (E_Y, E_J).
pub fn subject_priors(template: &[DVec3], joints: &[DVec3], priors: &Priors) -> (f64, f64) {
    let symmetry = priors.lambda_u
        * squared_distance(joints, &mirrored(joints, priors.joint_mirror))
        + squared_distance(template, &mirrored(template, priors.vertex_mirror));
    let regressor = squared_distance(&regress(priors.initial_regressor, template), joints);
    (symmetry, regressor)
}

/// Σ ‖a_i − b_i‖².
pub fn squared_distance(a: &[DVec3], b: &[DVec3]) -> f64 {
    a.iter().zip(b).map(|(p, q)| p.distance_squared(*q)).sum()
}
