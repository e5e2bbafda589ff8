//! The whole MoSh method on labelled marker data: stage I on a few frames, stage II on all,
//! held-out markers simulated from the fitted body, errors and timings collected.

use bodykit_smpl::{Betas, BodyParams};
use std::time::Instant;

use bodykit_smpl::Model;
use glam::DVec3;

use crate::body::Body;
use crate::energy::{Frame, MarkerTriangles, Placement};
use crate::prior::PosePrior;
use crate::stage1::{self, ShapeFit, Stage1Options};
use crate::stage2::{FrameFit, Stage2Options, Tracker};
use crate::{robust, MoshError};

/// Marker data in layout order: `frames[t][i]` is marker `i` at frame `t` (metres).
#[derive(Clone, Debug, PartialEq)]
pub struct MarkerData {
    /// Marker labels.
    pub labels: Vec<String>,
    /// Where each marker is defined on the model.
    pub placements: Vec<Placement>,
    /// Observations, `None` where missing.
    pub frames: Vec<Frame>,
}

impl MarkerData {
    /// Builds from a `(T, M, 3)` row-major array with NaN where missing.
    pub fn from_array(
        labels: Vec<String>,
        placements: Vec<Placement>,
        xyz: &[f64],
    ) -> Result<Self, MoshError> {
        let m = labels.len();
        if placements.len() != m || m == 0 || !xyz.len().is_multiple_of(3 * m) {
            return Err(MoshError::Input(format!(
                "marker data: {} labels, {} placements and {} coordinates do not form a (T, M, 3) array",
                m,
                placements.len(),
                xyz.len()
            )));
        }
        let frames = xyz
            .chunks_exact(3 * m)
            .map(|f| {
                f.chunks_exact(3)
                    .map(|p| {
                        let v = DVec3::new(p[0], p[1], p[2]);
                        v.is_finite().then_some(v)
                    })
                    .collect()
            })
            .collect();
        Ok(MarkerData {
            labels,
            placements,
            frames,
        })
    }

    /// Number of frames.
    pub fn num_frames(&self) -> usize {
        self.frames.len()
    }

    /// The markers whose label satisfies `keep`, in the same order.
    pub fn select(&self, keep: impl Fn(&str) -> bool) -> MarkerData {
        let idx: Vec<usize> = (0..self.labels.len())
            .filter(|&i| keep(&self.labels[i]))
            .collect();
        MarkerData {
            labels: idx.iter().map(|&i| self.labels[i].clone()).collect(),
            placements: idx.iter().map(|&i| self.placements[i]).collect(),
            frames: self
                .frames
                .iter()
                .map(|f| idx.iter().map(|&i| f[i]).collect())
                .collect(),
        }
    }
}

/// Options of the whole method.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MoshOptions {
    /// Stage I options.
    pub stage1: Stage1Options,
    /// Stage II options (soft tissue lives here).
    pub stage2: Stage2Options,
}

/// Everything MoSh estimates about a sequence.
#[derive(Clone, Debug, PartialEq)]
pub struct MoshResult {
    /// Stage I: shape, latent markers, suspects.
    pub shape: ShapeFit,
    /// Stage II per frame; `None` where skipped.
    pub fits: Vec<Option<FrameFit>>,
    /// Simulated held-out markers per frame (empty without held-out markers).
    pub heldout_sim: Vec<Vec<DVec3>>,
    /// Stage I seconds.
    pub stage1_s: f64,
    /// Stage II seconds.
    pub stage2_s: f64,
}

impl MoshResult {
    /// Frames stage II skipped.
    pub fn skipped_frames(&self) -> Vec<usize> {
        (0..self.fits.len())
            .filter(|&t| self.fits[t].is_none())
            .collect()
    }

    /// The body of a fitted frame: its pose and translation, and the shape β plus its
    /// soft-tissue deviation β_t, if any.
    pub fn frame_body(&self, fit: &FrameFit) -> BodyParams {
        let betas = crate::retarget::frame_betas(&self.shape.betas, fit.betas_t.as_deref(), 1.0);
        BodyParams::new(betas, fit.pose.clone(), fit.trans)
    }

    /// The fit of frame `t`, or of the nearest fitted frame for a skipped one.
    pub fn fit_or_nearest(&self, t: usize) -> Option<&FrameFit> {
        (0..self.fits.len())
            .flat_map(|d| [t.checked_sub(d), Some(t + d)])
            .flatten()
            .find_map(|s| self.fits.get(s).and_then(|f| f.as_ref()))
    }
}

/// Mean per-marker and overall errors of simulated vs observed markers (metres).
pub fn marker_errors(sim: &[Vec<DVec3>], observed: &[Frame]) -> (Vec<Option<f64>>, Option<f64>) {
    let m = observed.first().map_or(0, |f| f.len());
    let mut sum = vec![0.0; m];
    let mut count = vec![0usize; m];
    for (s, o) in sim.iter().zip(observed) {
        for i in 0..m {
            if let (Some(p), Some(o)) = (s.get(i).filter(|p| p.is_finite()), o[i]) {
                sum[i] += p.distance(o);
                count[i] += 1;
            }
        }
    }
    let total: usize = count.iter().sum();
    let mean = (total > 0).then(|| sum.iter().sum::<f64>() / total as f64);
    let per = sum
        .iter()
        .zip(&count)
        .map(|(s, &c)| (c > 0).then(|| s / c as f64))
        .collect();
    (per, mean)
}

/// Runs MoSh: `fit` markers drive the body; `heldout` markers (same frames) are only
/// simulated, from their initial placement on the fitted shape, to measure error.
pub fn run(
    model: &Model,
    fit: &MarkerData,
    heldout: Option<&MarkerData>,
    prior: &PosePrior,
    opts: &MoshOptions,
) -> Result<MoshResult, MoshError> {
    check_vertices(
        model,
        fit.placements
            .iter()
            .chain(heldout.iter().flat_map(|h| &h.placements)),
    )?;
    let (shape, stage1_s) = fit_shape(model, fit, prior, &opts.stage1)?;
    run_from_shape(model, fit, heldout, prior, &opts.stage2, shape, stage1_s)
}

/// Stage I alone on `data`, which may pool the frames of several captures of one subject (its
/// random frames are then drawn across them, as the thesis does); returns the fit and its seconds.
pub fn fit_shape(
    model: &Model,
    data: &MarkerData,
    prior: &PosePrior,
    opts: &Stage1Options,
) -> Result<(ShapeFit, f64), MoshError> {
    check_vertices(model, &data.placements)?;
    let t0 = Instant::now();
    let shape = stage1::fit_shape(
        &Body::new(model),
        &data.placements,
        &data.frames,
        prior,
        opts,
    )?;
    Ok((shape, t0.elapsed().as_secs_f64()))
}

/// Stage II and the held-out markers from a given stage-I `shape` (fitted to markers labelled
/// as `fit`'s, on `model`); `stage1_s` is recorded as the shape's cost.
pub fn run_from_shape(
    model: &Model,
    fit: &MarkerData,
    heldout: Option<&MarkerData>,
    prior: &PosePrior,
    opts: &Stage2Options,
    shape: ShapeFit,
    stage1_s: f64,
) -> Result<MoshResult, MoshError> {
    if shape.attachments.len() != fit.labels.len() {
        return Err(MoshError::Input(format!(
            "the shape has {} latent markers but the capture {} fitted markers",
            shape.attachments.len(),
            fit.labels.len()
        )));
    }
    let body = Body::new(model);
    let t1 = Instant::now();
    let tracker = Tracker::new(
        &body,
        &shape.betas,
        &shape.attachments,
        prior,
        robust::persistent_weights(&shape.suspect),
    );
    let fits = tracker.run(&fit.frames, opts)?;
    let stage2_s = t1.elapsed().as_secs_f64();

    let heldout_sim = match heldout {
        Some(h) => simulate_heldout(&body, &shape.betas, &h.placements, &fits)?,
        None => Vec::new(),
    };
    Ok(MoshResult {
        shape,
        fits,
        heldout_sim,
        stage1_s,
        stage2_s,
    })
}

/// Refuses a layout vertex the model lacks.
fn check_vertices<'a>(
    model: &Model,
    placements: impl IntoIterator<Item = &'a Placement>,
) -> Result<(), MoshError> {
    for p in placements {
        if p.vertex as usize >= model.num_vertices() {
            return Err(MoshError::Input(format!(
                "marker layout uses vertex {} but model {} has {} vertices",
                p.vertex,
                model.source,
                model.num_vertices()
            )));
        }
    }
    Ok(())
}

/// Held-out markers at their initial placement (Eq 3.1) on the fitted shape, moved with the
/// fitted poses.
fn simulate_heldout(
    body: &Body,
    betas: &Betas,
    placements: &[Placement],
    fits: &[Option<FrameFit>],
) -> Result<Vec<Vec<DVec3>>, MoshError> {
    let latent = stage1::initial_markers(body, betas, placements);
    let attachments = stage1::attach(body, betas, &latent);
    let faces: Vec<usize> = attachments.iter().map(|a| a.face).collect();
    let triangles = MarkerTriangles::new(body, &faces);
    fits.iter()
        .map(|f| match f {
            None => Ok(vec![DVec3::NAN; placements.len()]),
            Some(f) => {
                let b = crate::retarget::frame_betas(betas, f.betas_t.as_deref(), 1.0);
                let at = BodyParams::new(b, f.pose.clone(), f.trans);
                let posed = body.posed(&at, &triangles.vertices, false)?;
                Ok(attachments
                    .iter()
                    .enumerate()
                    .map(|(i, a)| a.position(triangles.corners(&posed, i)))
                    .collect())
            }
        })
        .collect()
}
