//! Greedy marker-set selection (thesis Sec 3.7, Eqs 3.11–3.13): starting from a candidate set,
//! repeatedly drop the marker whose removal least increases the error of body shapes estimated
//! from the remaining markers, measured as the RMSE over all vertices of a set of registrations.

use bodykit_autodiff::solve::{dogleg, DoglegOptions};
use bodykit_autodiff::{AutodiffError, Csr, LeastSquares};
use bodykit_smpl::{BodyParams, Skinning};
use glam::DVec3;
use rayon::prelude::*;

use crate::body::Body;
use crate::prior::PosePrior;
use crate::MoshError;

/// Data weight: residuals in centimetres, as in the MoSh energy.
const CM: f64 = 100.0;
/// Weights of the shape prior ‖β‖² and of the pose prior relative to the data term: Eq 3.12
/// has no prior; these only keep the fit well posed when few markers are left.
const SHAPE_WEIGHT: f64 = 1e-2;
const POSE_WEIGHT: f64 = 1e-2;

/// One step of the elimination: the markers left, the one just removed, and the RMSE (metres)
/// over all vertices of all registrations of bodies fitted to the markers left.
#[derive(Clone, Debug, PartialEq)]
pub struct SelectionStep {
    /// Markers in the set after this step.
    pub count: usize,
    /// Label removed at this step (`None` for the full candidate set).
    pub removed: Option<String>,
    /// RMSE over all vertices and registrations (metres).
    pub rmse: f64,
}

/// Fit of β, θ and γ to the registration vertices `targets` at model vertices `vids`
/// (Eq 3.12), regularised by the shape and pose priors so that few markers stay well posed.
struct VertexFit<'a> {
    body: &'a Body<'a>,
    prior: &'a PosePrior,
    vids: &'a [u32],
    targets: Vec<DVec3>,
}

impl VertexFit<'_> {
    fn split<'x>(&self, x: &'x [f64]) -> (&'x [f64], &'x [f64], DVec3) {
        let (nb, np) = (self.body.num_betas(), self.body.num_pose());
        (&x[..nb], &x[nb..nb + np], DVec3::from_slice(&x[nb + np..]))
    }
}

impl LeastSquares for VertexFit<'_> {
    fn num_params(&self) -> usize {
        self.body.num_betas() + self.body.num_pose() + 3
    }

    fn num_residuals(&self) -> usize {
        3 * self.vids.len() + self.body.num_betas() + self.prior.dim()
    }

    fn evaluate(
        &self,
        x: &[f64],
        jacobian: bool,
    ) -> Result<(Vec<f64>, Option<Csr>), AutodiffError> {
        let (betas, pose, trans) = self.split(x);
        let (nb, ncols) = (betas.len(), x.len());
        let posed = self
            .body
            .posed(
                &BodyParams::new(betas, pose.to_vec(), trans),
                self.vids,
                jacobian,
            )
            .map_err(|e| AutodiffError::invalid("marker selection body model", e))?;
        let mut r = Vec::with_capacity(self.num_residuals());
        for (p, t) in posed.positions.iter().zip(&self.targets) {
            r.extend_from_slice((CM * (*p - *t)).as_ref());
        }
        let sb = SHAPE_WEIGHT.sqrt();
        r.extend(betas.iter().map(|b| sb * b));
        let sp = POSE_WEIGHT.sqrt();
        self.prior.residuals(pose, sp, &mut r);
        if !jacobian {
            return Ok((r, None));
        }
        let mut trip = Vec::new();
        for (row, chunk) in posed.jacobian.chunks_exact(ncols).enumerate() {
            trip.extend(
                chunk
                    .iter()
                    .enumerate()
                    .filter(|(_, v)| **v != 0.0)
                    .map(|(c, v)| (row, c, CM * v)),
            );
        }
        let row0 = 3 * self.vids.len();
        trip.extend((0..nb).map(|b| (row0 + b, b, sb)));
        self.prior.jacobian(sp, row0 + nb, nb, &mut trip);
        let jac = Csr::from_triplets(r.len(), ncols, &trip)?;
        Ok((r, Some(jac)))
    }
}

/// Squared vertex error summed over the whole mesh of a body fitted to `registration` at the
/// vertices `vids` (Eq 3.13 for one registration).
fn fit_error(
    body: &Body,
    prior: &PosePrior,
    vids: &[u32],
    registration: &[DVec3],
) -> Result<f64, MoshError> {
    let (nb, np) = (body.num_betas(), body.num_pose());
    let problem = VertexFit {
        body,
        prior,
        vids,
        targets: vids.iter().map(|&v| registration[v as usize]).collect(),
    };
    let mut x0 = vec![0.0; nb + np + 3];
    x0[nb + 3..nb + np].copy_from_slice(&prior.mean);
    let at_zero = body.posed(&BodyParams::from_vector(&x0, nb), vids, false)?;
    let shift = problem
        .targets
        .iter()
        .zip(&at_zero.positions)
        .map(|(t, p)| *t - *p)
        .sum::<DVec3>()
        / vids.len() as f64;
    shift.write_to_slice(&mut x0[nb + np..]);
    let opts = DoglegOptions {
        max_iter: 50,
        ..DoglegOptions::default()
    };
    let x = dogleg(&problem, &x0, &opts)?.x;
    let fitted = body
        .model
        .forward(&BodyParams::from_vector(&x, nb), Skinning::Lbs)?;
    Ok(fitted
        .vertices
        .iter()
        .zip(registration)
        .map(|(p, q)| p.distance_squared(*q))
        .sum())
}

/// RMSE (metres) over all vertices of `registrations` of bodies fitted to the vertices `vids`.
pub fn rmse(
    body: &Body,
    prior: &PosePrior,
    vids: &[u32],
    registrations: &[Vec<DVec3>],
) -> Result<f64, MoshError> {
    let total = registrations
        .iter()
        .map(|reg| fit_error(body, prior, vids, reg))
        .sum::<Result<f64, MoshError>>()?;
    Ok((total / (registrations.len() * body.model.num_vertices()) as f64).sqrt())
}

/// Greedy backward elimination from `candidates` (label, vertex) down to `min_count`
/// markers; `on_step` sees each step as it is taken (for progress). Candidates are evaluated
/// in parallel.
pub fn greedy_elimination(
    body: &Body,
    prior: &PosePrior,
    candidates: &[(String, u32)],
    registrations: &[Vec<DVec3>],
    min_count: usize,
    mut on_step: impl FnMut(&SelectionStep),
) -> Result<Vec<SelectionStep>, MoshError> {
    let n = body.model.num_vertices();
    if registrations.is_empty() || registrations.iter().any(|r| r.len() != n) {
        return Err(MoshError::Input(format!(
            "marker selection: every registration needs the model's {n} vertices"
        )));
    }
    if min_count == 0 || min_count > candidates.len() {
        return Err(MoshError::Input(format!(
            "marker selection: cannot go from {} candidates down to {min_count}",
            candidates.len()
        )));
    }
    let mut set: Vec<(String, u32)> = candidates.to_vec();
    let vids = |s: &[(String, u32)]| s.iter().map(|(_, v)| *v).collect::<Vec<u32>>();
    let first = SelectionStep {
        count: set.len(),
        removed: None,
        rmse: rmse(body, prior, &vids(&set), registrations)?,
    };
    on_step(&first);
    let mut steps = vec![first];
    while set.len() > min_count {
        let errors = (0..set.len())
            .into_par_iter()
            .map(|drop| {
                let rest: Vec<u32> = (0..set.len())
                    .filter(|&i| i != drop)
                    .map(|i| set[i].1)
                    .collect();
                rmse(body, prior, &rest, registrations)
            })
            .collect::<Result<Vec<f64>, MoshError>>()?;
        let (best, err) = errors
            .iter()
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(b.1))
            .expect("the set is not empty");
        let (label, _) = set.remove(best);
        let step = SelectionStep {
            count: set.len(),
            removed: Some(label),
            rmse: *err,
        };
        on_step(&step);
        steps.push(step);
    }
    Ok(steps)
}
