//! Stage I (Sec 3.6 "Body Shape and Latent Markers"): latent markers, shape β, and the poses
//! and translations of a few random frames, solved jointly under a graduated schedule of the
//! regularisers (×40, 20, 10, 4, 2, 1), re-estimating every marker's nearest triangle between
//! stages. Frames with missing markers are used with the markers they have.

use bodykit_autodiff::solve::{dogleg, DoglegOptions};
use bodykit_smpl::{Betas, BodyParams};
use glam::DVec3;
use rand::rngs::StdRng;
use rand::seq::SliceRandom;
use rand::SeedableRng;

use crate::body::Body;
use crate::energy::{nearest_faces, Frame, MarkerTriangles, Placement, ShapeProblem, Weights};
use crate::latent::{self, Attachment};
use crate::prior::PosePrior;
use crate::robust;
use crate::stage2::{Stage2Options, Tracker};
use crate::MoshError;

/// Options of stage I.
#[derive(Clone, Debug, PartialEq)]
pub struct Stage1Options {
    /// Number of random frames (12 in the thesis).
    pub num_frames: usize,
    /// Seed of the frame choice.
    pub seed: u64,
    /// Multipliers of {λ_θ, λ_β, λ_I}, one solve each.
    pub schedule: Vec<f64>,
    /// Dogleg iterations per solve.
    pub iterations: usize,
    /// λ values.
    pub weights: Weights,
    /// Minimum observed markers for a frame to be eligible.
    pub min_markers: usize,
    /// Solve index after which suspect markers are detected and down-weighted.
    pub robust_after: usize,
}

impl Default for Stage1Options {
    fn default() -> Self {
        Stage1Options {
            num_frames: 12,
            seed: 0,
            schedule: vec![40.0, 20.0, 10.0, 4.0, 2.0, 1.0],
            iterations: 12,
            weights: Weights::STAGE1,
            min_markers: 5,
            robust_after: 2,
        }
    }
}

/// Result of stage I.
#[derive(Clone, Debug, PartialEq)]
pub struct ShapeFit {
    /// Intrinsic shape β.
    pub betas: Betas,
    /// Latent markers m̃_i (rest pose, metres).
    pub latent: Vec<DVec3>,
    /// The same markers attached to their nearest triangles.
    pub attachments: Vec<Attachment>,
    /// Indices of the frames used.
    pub frames: Vec<usize>,
    /// Pose of each used frame.
    pub poses: Vec<Vec<f64>>,
    /// Translation of each used frame.
    pub trans: Vec<DVec3>,
    /// Markers judged suspect (error far above the rest).
    pub suspect: Vec<bool>,
}

/// Initial markers v_i(β) of Eq 3.1: vertex plus `d_i` along the vertex normal.
pub fn initial_markers(body: &Body, betas: &Betas, placements: &[Placement]) -> Vec<DVec3> {
    let rest = |v: u32| body.rest_vertex(betas, v);
    placements
        .iter()
        .map(|p| {
            let (n, _) = latent::vertex_normal(&rest, &body.ring(p.vertex));
            rest(p.vertex) + n * p.distance
        })
        .collect()
}

/// Attaches latent markers to their nearest triangles of the rest mesh for `betas`.
pub fn attach(body: &Body, betas: &Betas, latent: &[DVec3]) -> Vec<Attachment> {
    let faces = nearest_faces(body, betas, latent);
    faces
        .iter()
        .zip(latent)
        .map(|(&f, &m)| {
            Attachment::new(
                f,
                body.model.faces[f].map(|v| body.rest_vertex(betas, v)),
                m,
            )
        })
        .collect()
}

/// The frames stage I uses: up to `count` random frames with at least `min_markers` observed.
pub fn choose_frames(data: &[Frame], count: usize, min_markers: usize, seed: u64) -> Vec<usize> {
    let mut usable: Vec<usize> = (0..data.len())
        .filter(|&t| data[t].iter().filter(|o| o.is_some()).count() >= min_markers)
        .collect();
    usable.shuffle(&mut StdRng::seed_from_u64(seed));
    usable.truncate(count);
    usable.sort_unstable();
    usable
}

/// Runs stage I on `data` (all frames; a subset is chosen).
pub fn fit_shape(
    body: &Body,
    placements: &[Placement],
    data: &[Frame],
    prior: &PosePrior,
    opts: &Stage1Options,
) -> Result<ShapeFit, MoshError> {
    let frames = choose_frames(data, opts.num_frames, opts.min_markers, opts.seed);
    if frames.is_empty() {
        return Err(MoshError::NoUsableFrames {
            needed: opts.min_markers,
        });
    }
    let nb = body.num_betas();
    let np = body.num_pose();
    let m = placements.len();
    let mut betas = Betas::zeros(nb);
    let mut latent = initial_markers(body, &betas, placements);
    let selected: Vec<Frame> = frames.iter().map(|&t| data[t].clone()).collect();

    // Initial poses: each frame tracked alone from a rigid alignment of the initial markers.
    let attachments = attach(body, &betas, &latent);
    let tracker = Tracker::new(body, &betas, &attachments, prior, vec![1.0; m]);
    let s2 = Stage2Options::default();
    let mut x = vec![0.0; nb];
    x.extend_from_slice(bodykit_smpl::points::flat(&latent));
    for obs in &selected {
        let fit = tracker.cold_start(obs, &s2)?;
        x.extend_from_slice(&fit.pose);
        x.extend_from_slice(fit.trans.as_ref());
    }

    let mut weights = vec![1.0; m];
    let mut suspect = vec![false; m];
    let mut faces = nearest_faces(body, &betas, &latent);
    for (stage, &factor) in opts.schedule.iter().enumerate() {
        let problem = ShapeProblem::new(
            body,
            placements,
            &selected,
            &weights,
            prior,
            opts.weights.regularised(factor),
            faces,
        );
        let lay = problem.layout();
        let dopts = DoglegOptions {
            max_iter: opts.iterations,
            ..DoglegOptions::default()
        };
        x = dogleg(&problem, &x, &dopts)?.x;
        betas.copy_from_slice(&x[..nb]);
        latent = (0..m)
            .map(|i| DVec3::from_slice(&x[lay.latent(i)..lay.latent(i) + 3]))
            .collect();
        faces = nearest_faces(body, &betas, &latent);
        if stage == opts.robust_after {
            let errors = marker_errors(body, &betas, &latent, &selected, &x, lay.frame(0), np)?;
            suspect = robust::suspects(&errors);
            weights = robust::persistent_weights(&suspect);
        }
    }
    let off = |f: usize| nb + 3 * m + f * (np + 3);
    Ok(ShapeFit {
        attachments: attach(body, &betas, &latent),
        poses: (0..frames.len())
            .map(|f| x[off(f)..off(f) + np].to_vec())
            .collect(),
        trans: (0..frames.len())
            .map(|f| DVec3::from_slice(&x[off(f) + np..off(f) + np + 3]))
            .collect(),
        betas,
        latent,
        frames,
        suspect,
    })
}

/// Per-marker errors (metres) over the stage-I frames at parameters `x`.
fn marker_errors(
    body: &Body,
    betas: &Betas,
    latent: &[DVec3],
    frames: &[Frame],
    x: &[f64],
    first_frame: usize,
    np: usize,
) -> Result<Vec<Vec<f64>>, MoshError> {
    let attachments = attach(body, betas, latent);
    let faces: Vec<usize> = attachments.iter().map(|a| a.face).collect();
    let triangles = MarkerTriangles::new(body, &faces);
    let mut errors = vec![Vec::new(); latent.len()];
    for (f, obs) in frames.iter().enumerate() {
        let off = first_frame + f * (np + 3);
        let trans = DVec3::from_slice(&x[off + np..off + np + 3]);
        let at = BodyParams::new(betas.clone(), x[off..off + np].to_vec(), trans);
        let posed = body.posed(&at, &triangles.vertices, false)?;
        for (i, (a, o)) in attachments.iter().zip(obs).enumerate() {
            if let Some(o) = o {
                errors[i].push(a.position(triangles.corners(&posed, i)).distance(*o));
            }
        }
    }
    Ok(errors)
}
