//! Shape training (thesis Sec 5.4.2): pose-normalise each multi-shape registration V_j, then PCA
//! the rest shapes into T̄ and 𝒮. The pose θ_j comes from the edge objective (Eq 5.15) with the
//! pose-trained model's mean template; the rest shape is
//! T̂_j = argmin_T ‖W(T + B_P(θ_j), 𝒥T, θ_j, 𝒲) − V_j‖².
//!
//! For a fixed pose that objective is linear in T: the posed vertex is
//! v_i = M_i (T_i + P_i(θ)) + U_i 𝒥T, with M_i = Σ_k w_ik R_k and U_i the blend of the joints'
//! translations G'_k, which are linear in the rest joints J = 𝒥T. Its 3N × 3N system is square,
//! so the minimum reproduces V_j exactly; it is solved in closed form by eliminating T through
//! the block-diagonal M (z = 𝒥T then solves a 3K × 3K system), which is exact, not iterative.
//!
//! Eq 5.15 fits the *mean* template to every registration, so each pose is biased by the
//! subject's shape and the rest shapes keep part of it. Beyond the thesis, optional refinements
//! refit β, θ and t of every registration by vertex distances with the trained space, then
//! pose-normalise at that θ and redo the PCA.

use std::ops::ControlFlow;
use std::sync::atomic::{AtomicUsize, Ordering};

use bodykit_smpl::kinematics::Rig;
use bodykit_smpl::rigid::centroid;
use bodykit_smpl::{BodyParams, Gender, Model};
use faer::linalg::solvers::Solve;
use faer::Mat;
use glam::{DMat3, DVec3};
use rayon::prelude::*;

use crate::default_model::Progress;
use crate::error::{Result, TrainError};
use crate::fit::{self, fit_pose_to_edges, fit_vertices, Edges, FitOptions};
use crate::pca::SamplePca;
use crate::registrations::Registrations;

/// What to train.
#[derive(Clone, Debug, PartialEq)]
pub struct ShapeOptions {
    /// Shape components |β| of the trained model.
    pub components: usize,
    /// Gender label of the trained model (train one model per gender's registrations).
    pub gender: Gender,
    /// Refinements after the first PCA: each refits β, θ and t of every registration to its
    /// vertices with the trained model, pose-normalises it at that θ and redoes the PCA. They
    /// remove what Eq 5.15's pose bias leaves in the rest shapes.
    pub refinements: usize,
    /// The pose fits.
    pub fit: FitOptions,
}

impl Default for ShapeOptions {
    fn default() -> Self {
        ShapeOptions {
            components: 10,
            gender: Gender::Neutral,
            refinements: 2,
            fit: FitOptions::default(),
        }
    }
}

/// A shape-trained model and what training found.
pub struct ShapeTrained {
    /// The input model's 𝒲, 𝒫, 𝒥 and tree with the new T̄ and 𝒮.
    pub model: Model,
    /// Pose of each registration from Eq 5.15 (3K each).
    pub poses: Vec<Vec<f64>>,
    /// Pose-normalised rest shape of each subject (ascending subject id), centroid at the input
    /// template's: the PCA's samples.
    pub rest_shapes: Vec<Vec<DVec3>>,
    /// Training explained variance with 0..=K components.
    pub explained: Vec<f64>,
}

/// The rest shape T̂ whose LBS at `pose`, with the model's 𝒲, 𝒫 and 𝒥, is `target` (see the
/// module docs). Errors when the pose makes the system singular.
pub fn rest_shape(model: &Model, pose: &[f64], target: &[DVec3]) -> Result<Vec<DVec3>> {
    let (n, k) = (model.num_vertices(), model.num_joints());
    model
        .check_params(&BodyParams::new([], pose.to_vec(), DVec3::ZERO))
        .map_err(|e| TrainError::Model(e.to_string()))?;
    if target.len() != n {
        return Err(TrainError::setting(
            "registration",
            format!("{} vertices, the model has {n}", target.len()),
        ));
    }
    let singular = |what: String| TrainError::Numerical {
        stage: "pose normalisation",
        what,
    };
    let rig = Rig::new(model, vec![DVec3::ZERO; k], pose);
    // G'_k's translation as a linear map of the rest joints: column (3j + c) is the response to a
    // unit joint j along c (the rig is linear in the joints at a fixed pose).
    let mut d = vec![DMat3::ZERO; k * k]; // d[kk·K + j]: 3×3 block, column c
    for j in 0..k {
        for c in 0..3 {
            let mut joints = vec![DVec3::ZERO; k];
            joints[j][c] = 1.0;
            let unit = Rig::new(model, joints, pose);
            for (kk, &t) in unit.rel_trans.iter().enumerate() {
                *d[kk * k + j].col_mut(c) = t;
            }
        }
    }
    let feats = rig.pose_feature();
    let npf = model.num_pose_features();
    // Per vertex: M_i⁻¹ and y_i = V_i − M_i P_i(θ).
    let mut m_inv = Vec::with_capacity(n);
    let mut y = Vec::with_capacity(n);
    for (v, w) in model.weights.chunks_exact(k).enumerate() {
        let mut m = DMat3::ZERO;
        for (kk, &wk) in w.iter().enumerate().filter(|(_, w)| **w != 0.0) {
            m += wk * rig.world_rot[kk];
        }
        let corrective = |c: usize| -> f64 {
            let row = &model.posedirs[(3 * v + c) * npf..][..npf];
            row.iter().zip(&feats).map(|(a, b)| a * b).sum()
        };
        let mp = m * DVec3::new(corrective(0), corrective(1), corrective(2));
        let inv = invert(&m).ok_or_else(|| {
            singular(format!(
                "the blended rotation of vertex {v} is singular at this pose"
            ))
        })?;
        m_inv.push(inv);
        y.push(target[v] - mp);
    }
    // U_i (3 × 3K) = Σ_k w_ik D_k, applied to z: the vertex's offset from the joints.
    let u_times = |v: usize, z: &[f64]| -> DVec3 {
        let w = &model.weights[v * k..(v + 1) * k];
        let mut out = DVec3::ZERO;
        for (kk, &wk) in w.iter().enumerate().filter(|(_, w)| **w != 0.0) {
            for j in 0..k {
                out += wk * (d[kk * k + j] * DVec3::from_slice(&z[3 * j..]));
            }
        }
        out
    };
    // (I + 𝒥 M⁻¹ U) z = 𝒥 M⁻¹ y over the regressor's vertices.
    let mut g = Mat::<f64>::identity(3 * k, 3 * k);
    let mut rhs = Mat::<f64>::zeros(3 * k, 1);
    let mut unit = vec![0.0; 3 * k];
    let mut mu_cache: std::collections::HashMap<u32, Vec<DVec3>> = Default::default();
    for (jk, row) in model.j_regressor.iter().enumerate() {
        for &(v, w) in row {
            let mu = mu_cache.entry(v).or_insert_with(|| {
                (0..3 * k)
                    .map(|col| {
                        unit.fill(0.0);
                        unit[col] = 1.0;
                        m_inv[v as usize] * u_times(v as usize, &unit)
                    })
                    .collect()
            });
            for (col, mu_col) in mu.iter().enumerate() {
                for r in 0..3 {
                    g[(3 * jk + r, col)] += w * mu_col[r];
                }
            }
            let my = m_inv[v as usize] * y[v as usize];
            for r in 0..3 {
                rhs[(3 * jk + r, 0)] += w * my[r];
            }
        }
    }
    let z = g.partial_piv_lu().solve(&rhs);
    let z: Vec<f64> = (0..3 * k).map(|i| z[(i, 0)]).collect();
    if z.iter().any(|x| !x.is_finite()) {
        return Err(singular("the joint system is singular at this pose".into()));
    }
    Ok((0..n).map(|v| m_inv[v] * (y[v] - u_times(v, &z))).collect())
}

/// Inverse of a 3×3 matrix by cofactors divided by the determinant (glam's `inverse` would
/// multiply by its reciprocal, and not refuse a near-singular matrix), None when (nearly)
/// singular.
fn invert(m: &DMat3) -> Option<DMat3> {
    let at = |r: usize, s: usize| m.col(s)[r];
    let c = |r: usize, s: usize| {
        let (r1, r2) = ((r + 1) % 3, (r + 2) % 3);
        let (s1, s2) = ((s + 1) % 3, (s + 2) % 3);
        at(r1, s1) * at(r2, s2) - at(r1, s2) * at(r2, s1)
    };
    let det = at(0, 0) * c(0, 0) + at(0, 1) * c(0, 1) + at(0, 2) * c(0, 2);
    if det.is_nan() || det.abs() <= 1e-9 {
        return None;
    }
    // Entry (r, s) of the inverse is c(s, r) / det; glam takes columns, so column s holds c(s, ·).
    Some(DMat3::from_cols_array_2d(&std::array::from_fn(|s| {
        std::array::from_fn(|r| c(s, r) / det)
    })))
}

/// Pose-normalises one registration: θ by Eq 5.15 with the model's template (β = 0), then
/// [`centred_rest_shape`].
pub fn pose_normalise(
    model: &Model,
    edges: &Edges,
    target: &[DVec3],
    opts: &FitOptions,
) -> Result<Normalised> {
    let pose0 = vec![0.0; 3 * model.num_joints()];
    let pose = fit_pose_to_edges(model, edges, &[], target, &pose0, opts)?;
    let rest = centred_rest_shape(model, &pose, target)?;
    Ok((pose, rest))
}

/// [`rest_shape`] moved so its centroid is the model template's (the registration's global
/// translation is not shape).
pub fn centred_rest_shape(model: &Model, pose: &[f64], target: &[DVec3]) -> Result<Vec<DVec3>> {
    let mut rest = rest_shape(model, pose, target)?;
    let shift = centroid(&model.v_template) - centroid(&rest);
    rest.iter_mut().for_each(|p| *p += shift);
    Ok(rest)
}

/// A registration's pose θ (3K) and its pose-normalised rest shape.
type Normalised = (Vec<f64>, Vec<DVec3>);

/// (pose, rest shape) of every registration by `normalise`, in parallel, reporting `stage`.
fn normalise_all(
    registrations: &Registrations,
    stage: &str,
    progress: Progress,
    normalise: impl Fn(usize, &[DVec3]) -> Result<Normalised> + Sync,
) -> Result<Vec<Normalised>> {
    let total = registrations.len();
    let done = AtomicUsize::new(0);
    if progress(stage, 0, total).is_break() {
        return Err(TrainError::Interrupted);
    }
    registrations
        .vertices
        .par_iter()
        .enumerate()
        .map(|(r, target)| {
            let out = normalise(r, target).map_err(|e| match e {
                TrainError::Numerical { stage, what } => TrainError::Numerical {
                    stage,
                    what: format!(
                        "{} registration {r}: {what}",
                        registrations.source.display()
                    ),
                },
                e => e,
            })?;
            let d = done.fetch_add(1, Ordering::SeqCst) + 1;
            match progress(stage, d, total) {
                ControlFlow::Continue(()) => Ok(out),
                ControlFlow::Break(()) => Err(TrainError::Interrupted),
            }
        })
        .collect()
}

/// Vertex-wise mean of meshes with the same vertex count (e.g. T̂_μ, the mean of pose training's
/// subject templates); empty for no meshes.
pub fn mean_shape<'a>(meshes: impl ExactSizeIterator<Item = &'a [DVec3]>) -> Vec<DVec3> {
    let count = meshes.len() as f64;
    let mut mean: Vec<DVec3> = Vec::new();
    for mesh in meshes {
        mean.resize(mesh.len(), DVec3::ZERO);
        for (m, p) in mean.iter_mut().zip(mesh) {
            *m += *p / count;
        }
    }
    mean
}

/// PCA of the subjects' mean rest shapes into a model with `pose_model`'s 𝒲, 𝒫, 𝒥.
fn pca_model(
    pose_model: &Model,
    registrations: &Registrations,
    normalised: Vec<Normalised>,
    opts: &ShapeOptions,
) -> Result<ShapeTrained> {
    let n = pose_model.num_vertices();
    let rest_shapes: Vec<Vec<DVec3>> = registrations
        .subjects()
        .iter()
        .map(|&s| {
            let regs = registrations.of_subject(s);
            mean_shape(regs.iter().map(|&r| normalised[r].1.as_slice()))
        })
        .collect();
    let samples = Mat::from_fn(rest_shapes.len(), 3 * n, |s, i| {
        rest_shapes[s][i / 3][i % 3]
    });
    let pca = SamplePca::fit(&samples, opts.components)?;
    let model = Model {
        v_template: bodykit_smpl::points::from_flat(&pca.mean),
        shapedirs: pca.shapedirs(),
        num_betas: opts.components,
        gender: opts.gender,
        source: format!("shape-trained from {}", registrations.source.display()),
        ..pose_model.clone()
    };
    Ok(ShapeTrained {
        model: Model::new(model).map_err(|e| TrainError::Model(e.to_string()))?,
        poses: normalised.into_iter().map(|(p, _)| p).collect(),
        rest_shapes,
        explained: (0..=opts.components)
            .map(|k| pca.explained_variance(k))
            .collect(),
    })
}

/// Trains T̄ and 𝒮 from the multi-shape `registrations` on top of `pose_model` (its 𝒲, 𝒫, 𝒥,
/// and its template as T̂_μ for the pose fits). A subject with several registrations contributes
/// the mean of their rest shapes. `progress` sees ("pose normalisation", done, R), then
/// ("pose refinement", done, R) once per refinement; a break stops with
/// [`TrainError::Interrupted`].
pub fn train(
    pose_model: &Model,
    registrations: &Registrations,
    opts: &ShapeOptions,
    progress: Progress,
) -> Result<ShapeTrained> {
    registrations.require_subjects(opts.components)?;
    let n = pose_model.num_vertices();
    registrations.require_vertices(n)?;
    let edges = Edges::new(&pose_model.faces, n);
    let normalised = normalise_all(registrations, "pose normalisation", progress, |_, v| {
        pose_normalise(pose_model, &edges, v, &opts.fit)
    })?;
    let mut trained = pca_model(pose_model, registrations, normalised, opts)?;
    for _ in 0..opts.refinements {
        let model = &trained.model;
        let normalised = normalise_all(registrations, "pose refinement", progress, |r, v| {
            let start = fit::centred(
                model,
                BodyParams::new([], trained.poses[r].clone(), DVec3::ZERO),
                v,
            )?;
            let fit = fit_vertices(model, model.num_betas, v, &start, &opts.fit)?;
            let rest = centred_rest_shape(model, &fit.pose, v)?;
            Ok((fit.pose, rest))
        })?;
        trained = pca_model(pose_model, registrations, normalised, opts)?;
    }
    Ok(trained)
}
