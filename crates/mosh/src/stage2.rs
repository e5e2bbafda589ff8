//! Stage II (Sec 3.6 "Pose"): per-frame pose and translation, warm-started from the previous
//! frame, with the shape and marker attachments of stage I held fixed; optionally per-frame
//! soft-tissue shape deviations β_t. Frames run in parallel chunks that overlap so that each
//! chunk's cold start has settled before its kept frames begin.

use bodykit_autodiff::solve::{dogleg, DoglegOptions};
use bodykit_smpl::kinematics::axis_angle;
use bodykit_smpl::rigid::{centroid, procrustes};
use bodykit_smpl::Betas;
use glam::DVec3;
use rayon::prelude::*;

use crate::body::Body;
use crate::energy::{Frame, MarkerTriangles, Weights};
use crate::latent::Attachment;
use crate::pose_energy::PoseProblem;
use crate::prior::PosePrior;
use crate::robust;
use crate::MoshError;

/// The fixed quantities stage II tracks a body with.
pub struct Tracker<'a> {
    /// Body model.
    pub body: &'a Body<'a>,
    /// Intrinsic shape β.
    pub betas: &'a Betas,
    /// Markers fixed to their triangles.
    pub attachments: &'a [Attachment],
    /// Vertices of those triangles.
    pub triangles: MarkerTriangles,
    /// Pose prior.
    pub prior: &'a PosePrior,
    /// Persistent per-marker data weights (1 = full; lower for suspect markers).
    pub marker_weights: Vec<f64>,
    /// `prior.gram()`, computed once for every frame's normal equations.
    prior_gram: Vec<f64>,
}

/// Options of stage II.
#[derive(Clone, Debug, PartialEq)]
pub struct Stage2Options {
    /// λ values.
    pub weights: Weights,
    /// Optimise soft-tissue β_t per frame.
    pub soft_tissue: bool,
    /// Dogleg iterations per warm-started frame, at most.
    pub max_iter: usize,
    /// A frame's solve stops once an accepted step lowers the cost by less than this
    /// fraction of it (dogleg's e_3): warm-started frames converge in about three steps, and
    /// later ones only burn evaluations on rejected trial steps.
    pub rel_tol: f64,
    /// Frames a chunk re-solves before its first kept frame.
    pub overlap: usize,
    /// Minimum observed markers for a frame to be fitted.
    pub min_markers: usize,
}

impl Default for Stage2Options {
    fn default() -> Self {
        Stage2Options {
            weights: Weights::STAGE2,
            soft_tissue: false,
            max_iter: 8,
            rel_tol: 1e-4,
            overlap: 6,
            min_markers: 5,
        }
    }
}

/// One fitted frame.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameFit {
    /// Pose, 3K axis-angle.
    pub pose: Vec<f64>,
    /// Translation (metres).
    pub trans: DVec3,
    /// Soft-tissue deviation β_t (soft tissue only).
    pub betas_t: Option<Vec<f64>>,
    /// Simulated markers.
    pub simulated: Vec<DVec3>,
}

impl FrameFit {
    /// The parameter vector `[pose | trans | β_t]`.
    fn params(&self) -> Vec<f64> {
        let mut x = self.pose.clone();
        x.extend_from_slice(self.trans.as_ref());
        if let Some(bt) = &self.betas_t {
            x.extend_from_slice(bt);
        }
        x
    }
}

/// Graduated prior schedule of a cold start (no previous frame to start from).
const COLD_SCHEDULE: [f64; 3] = [20.0, 4.0, 1.0];

impl<'a> Tracker<'a> {
    /// A tracker for markers `attachments` on the body of shape `betas`, with per-marker data
    /// weights `marker_weights` (1 = full).
    pub fn new(
        body: &'a Body<'a>,
        betas: &'a Betas,
        attachments: &'a [Attachment],
        prior: &'a PosePrior,
        marker_weights: Vec<f64>,
    ) -> Self {
        let faces: Vec<usize> = attachments.iter().map(|a| a.face).collect();
        Tracker {
            body,
            betas,
            attachments,
            triangles: MarkerTriangles::new(body, &faces),
            prior,
            marker_weights,
            prior_gram: prior.gram(),
        }
    }

    /// Number of markers.
    pub fn num_markers(&self) -> usize {
        self.attachments.len()
    }

    /// Stage II's problem for one frame.
    fn problem<'p>(
        &'p self,
        observed: &'p [Option<DVec3>],
        history: Option<[&'p [f64]; 2]>,
        weights: Weights,
        opts: &Stage2Options,
    ) -> PoseProblem<'p> {
        PoseProblem {
            body: self.body,
            attachments: self.attachments,
            triangles: &self.triangles,
            betas: self.betas,
            observed,
            marker_weights: &self.marker_weights,
            prior: self.prior,
            prior_gram: &self.prior_gram,
            weights,
            history,
            soft_tissue: opts.soft_tissue,
        }
    }

    /// Solves one frame from `start` (whose simulated markers set the robust weights), with
    /// pose history for velocity constancy.
    fn solve(
        &self,
        observed: &[Option<DVec3>],
        start: &FrameFit,
        history: Option<[&[f64]; 2]>,
        weights: Weights,
        opts: &Stage2Options,
        max_iter: usize,
    ) -> Result<FrameFit, MoshError> {
        let np = self.body.num_pose();
        let mut problem = self.problem(observed, history, weights, opts);
        let weights_now = robust::frame_weights(&self.marker_weights, &start.simulated, observed);
        problem.marker_weights = &weights_now;
        let dopts = DoglegOptions {
            max_iter,
            e_3: opts.rel_tol,
            ..DoglegOptions::default()
        };
        let report = dogleg(&problem, &start.params(), &dopts)?;
        let simulated = problem.simulate(&report.x)?;
        Ok(FrameFit {
            pose: report.x[..np].to_vec(),
            trans: DVec3::from_slice(&report.x[np..np + 3]),
            betas_t: opts.soft_tissue.then(|| report.x[np + 3..].to_vec()),
            simulated,
        })
    }

    /// Fits a frame with no previous solution: rigid alignment of the rest-pose markers, then
    /// a short graduated solve.
    pub fn cold_start(
        &self,
        observed: &[Option<DVec3>],
        opts: &Stage2Options,
    ) -> Result<FrameFit, MoshError> {
        let np = self.body.num_pose();
        let nb = self.body.num_betas();
        let rest: Vec<DVec3> = self
            .attachments
            .iter()
            .map(|a| {
                let tri =
                    self.body.model.faces[a.face].map(|v| self.body.rest_vertex(self.betas, v));
                crate::latent::TriangleFrame::new(tri).to_world(a.coords)
            })
            .collect();
        let root = self.body.model.rest_joints(self.betas)[0];
        let (rot, trans) = rigid_init(&rest, observed, root)?;
        let mut pose = vec![0.0; np];
        rot.write_to_slice(&mut pose[..3]);
        let mut fit = FrameFit {
            pose,
            trans,
            betas_t: opts.soft_tissue.then(|| vec![0.0; nb]),
            simulated: Vec::new(),
        };
        fit.simulated = self
            .problem(observed, None, opts.weights, opts)
            .simulate(&fit.params())?;
        for factor in COLD_SCHEDULE {
            let weights = opts.weights.regularised(factor);
            fit = self.solve(observed, &fit, None, weights, opts, 15)?;
        }
        Ok(fit)
    }

    /// Fits frames `range` of `data` in order, cold-starting the first usable one.
    fn track(
        &self,
        data: &[Frame],
        range: std::ops::Range<usize>,
        opts: &Stage2Options,
    ) -> Result<Vec<Option<FrameFit>>, MoshError> {
        let mut out = Vec::with_capacity(range.len());
        let mut hist: Vec<Vec<f64>> = Vec::new();
        for t in range {
            let obs = &data[t];
            if obs.iter().filter(|o| o.is_some()).count() < opts.min_markers {
                out.push(None);
                hist.clear();
                continue;
            }
            let fit = match out.iter().rev().flatten().next() {
                None => self.cold_start(obs, opts)?,
                Some(prev) => {
                    let history = (hist.len() >= 2).then(|| {
                        [
                            hist[hist.len() - 1].as_slice(),
                            hist[hist.len() - 2].as_slice(),
                        ]
                    });
                    self.solve(obs, prev, history, opts.weights, opts, opts.max_iter)?
                }
            };
            hist.push(fit.pose.clone());
            if hist.len() > 2 {
                hist.remove(0);
            }
            out.push(Some(fit));
        }
        Ok(out)
    }

    /// Fits every frame of `data`: `None` for frames with fewer than `min_markers` observed
    /// markers. Frames are split into one chunk per worker thread; each chunk starts
    /// `overlap` frames early and drops those.
    pub fn run(
        &self,
        data: &[Frame],
        opts: &Stage2Options,
    ) -> Result<Vec<Option<FrameFit>>, MoshError> {
        let n = data.len();
        let chunks = rayon::current_num_threads()
            .max(1)
            .min(n.div_ceil(4 * opts.overlap.max(1)).max(1));
        let len = n.div_ceil(chunks);
        let parts: Vec<Result<Vec<Option<FrameFit>>, MoshError>> = (0..chunks)
            .into_par_iter()
            .map(|c| {
                let start = c * len;
                let end = ((c + 1) * len).min(n);
                let lead = start.saturating_sub(opts.overlap);
                let fits = self.track(data, lead..end, opts)?;
                Ok(fits.into_iter().skip(start - lead).collect())
            })
            .collect();
        let mut out = Vec::with_capacity(n);
        for p in parts {
            out.extend(p?);
        }
        Ok(out)
    }
}

/// Root rotation (axis-angle) and translation that best align rest-pose markers `rest` with
/// the observed ones (Kabsch), for a body rotating about its root joint `root`.
pub fn rigid_init(
    rest: &[DVec3],
    observed: &[Option<DVec3>],
    root: DVec3,
) -> Result<(DVec3, DVec3), MoshError> {
    let (a, b): (Vec<DVec3>, Vec<DVec3>) = rest
        .iter()
        .zip(observed)
        .filter_map(|(r, o)| o.map(|o| (*r, o)))
        .unzip();
    if a.len() < 3 {
        return Err(MoshError::Input(format!(
            "rigid alignment needs at least 3 observed markers, found {}",
            a.len()
        )));
    }
    let r = procrustes(&a, &b);
    // Observed ≈ R (rest - root) + root + t with the centroids aligned.
    let trans = centroid(&b) - r * (centroid(&a) - root) - root;
    Ok((axis_angle(&r), trans))
}
