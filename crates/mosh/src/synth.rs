//! Synthetic MoSh benchmark: a known body (random β), a smooth motion, and markers placed as a
//! technician would — `d` off the skin along the normal, displaced by up to ±`placement_error`
//! along the surface, observed with Gaussian noise and occasional dropouts — in a z-up world
//! like a C3D file's. Ground truth stays available for shape and pose errors.

use bodykit_smpl::{Betas, BodyParams, Model, Skinning};
use glam::{DQuat, DVec3};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Normal, StandardNormal};

use crate::body::Body;
use crate::energy::{nearest_faces, Placement};
use crate::latent;
use crate::markerset_default;
use crate::pipeline::MarkerData;
use crate::prior::PosePrior;
use crate::stage1;
use crate::surface;
use crate::MoshError;

/// Generator settings.
#[derive(Clone, Debug, PartialEq)]
pub struct SynthOptions {
    /// Number of frames.
    pub num_frames: usize,
    /// Frame rate (Hz).
    pub fps: f64,
    /// Standard deviation of the true β.
    pub betas_std: f64,
    /// Uniform tangential placement error per axis (metres).
    pub placement_error: f64,
    /// Observation noise standard deviation (metres).
    pub noise: f64,
    /// Probability that a marker sample is missing.
    pub missing: f64,
    /// Amplitude of each whitened pose-prior coordinate (1 = one standard deviation).
    pub amplitude: f64,
    /// Random seed.
    pub seed: u64,
}

impl Default for SynthOptions {
    fn default() -> Self {
        SynthOptions {
            num_frames: 120,
            fps: 60.0,
            betas_std: 1.0,
            placement_error: 0.01,
            noise: 0.001,
            missing: 0.02,
            amplitude: 1.0,
            seed: 1,
        }
    }
}

/// A generated sequence with its ground truth.
#[derive(Clone, Debug, PartialEq)]
pub struct SynthSequence {
    /// True shape.
    pub betas: Betas,
    /// True poses, 3K each.
    pub poses: Vec<Vec<f64>>,
    /// True translations.
    pub trans: Vec<DVec3>,
    /// True latent markers.
    pub latent: Vec<DVec3>,
    /// Observed markers (noisy, with dropouts).
    pub data: MarkerData,
}

impl SynthSequence {
    /// The true body of frame `t`.
    pub fn body(&self, t: usize) -> BodyParams {
        BodyParams::new(self.betas.clone(), self.poses[t].clone(), self.trans[t])
    }
}

/// The benchmark's held-out markers: five `ext67` sites outside `cmu41` (front upper arm and
/// thigh, scapula, calf, front forearm), so either set is fitted whole and both predict the same
/// markers.
pub const HELD_OUT: &str = "LUPF,RTHF,LSCA,LSHB,RFRF";

/// The markers a synthetic subject wears: the fitted set `markerset` (one of
/// [`crate::markerset_catalog::SETS`]) and every `holdout` label, from that set or else from `ext67`,
/// as the thesis' subjects wore 89 markers, fitted at most 67 and predicted the rest.
pub fn worn_markers(
    model: &Model,
    markerset: &str,
    holdout: &[String],
) -> Result<(Vec<String>, Vec<Placement>), MoshError> {
    let place = |name: &str| -> Result<_, MoshError> {
        let layout = markerset_default::place_named(model, name).ok_or_else(|| {
            MoshError::Input(format!(
                "marker set {name}: expected one of {}",
                crate::markerset_catalog::names()
            ))
        })??;
        Ok(Placement::from_layout(&layout))
    };
    let (mut labels, mut placements) = place(markerset)?;
    let (all_labels, all_placements) = place(markerset_default::NAME_67)?;
    for h in holdout {
        if labels.contains(h) {
            continue;
        }
        let i = all_labels.iter().position(|l| l == h).ok_or_else(|| {
            MoshError::Input(format!(
                "held-out marker {h}: not a marker of {markerset} or {}",
                markerset_default::NAME_67
            ))
        })?;
        labels.push(h.clone());
        placements.push(all_placements[i]);
    }
    Ok((labels, placements))
}

/// Generates a sequence for markers `placements` (labelled `labels`) on `model`.
pub fn generate(
    model: &Model,
    labels: &[String],
    placements: &[Placement],
    prior: &PosePrior,
    opts: &SynthOptions,
) -> Result<SynthSequence, MoshError> {
    let body = Body::new(model);
    let mut rng = StdRng::seed_from_u64(opts.seed);
    let betas: Betas = (0..model.num_betas)
        .map(|_| {
            let z: f64 = StandardNormal.sample(&mut rng);
            opts.betas_std * z
        })
        .collect();

    // True markers: Eq 3.1 placement, slid by the placement error along the tangent plane and
    // put back at the marker's skin distance from the nearest surface point (on a curved body
    // the tangent slide alone leaves them 6-14 mm from the skin instead of 9.5).
    let initial = stage1::initial_markers(&body, &betas, placements);
    let rest = |v: u32| body.rest_vertex(&betas, v);
    let (slid, normals): (Vec<DVec3>, Vec<DVec3>) = initial
        .iter()
        .zip(placements)
        .map(|(&m, p)| {
            let (n, _) = latent::vertex_normal(&rest, &body.ring(p.vertex));
            let t1 = n.any_orthonormal_vector();
            let t2 = n.cross(t1);
            let e = opts.placement_error;
            (
                m + t1 * rng.gen_range(-e..=e) + t2 * rng.gen_range(-e..=e),
                n,
            )
        })
        .unzip();
    let latent: Vec<DVec3> = nearest_faces(&body, &betas, &slid)
        .into_iter()
        .zip(slid.iter().zip(&normals).zip(placements))
        .map(|(face, ((&m, &n), p))| {
            let skin = surface::closest_point(m, model.faces[face].map(rest)).point;
            skin + (m - skin).normalize_or(n) * p.distance
        })
        .collect();
    let attachments = stage1::attach(&body, &betas, &latent);

    // Motion: every whitened coordinate of the pose prior oscillates with its own frequency and
    // phase, so each frame's body pose is as typical under the prior (correlations included)
    // as a sample from it; the body turns slowly and walks forward, all in a z-up world.
    let k = model.num_joints();
    let freqs: Vec<f64> = (0..3 * k).map(|_| rng.gen_range(0.3..1.2)).collect();
    let phases: Vec<f64> = (0..3 * k)
        .map(|_| rng.gen_range(0.0..std::f64::consts::TAU))
        .collect();
    let mut poses = Vec::with_capacity(opts.num_frames);
    let mut trans = Vec::with_capacity(opts.num_frames);
    // SMPL's y-up frame to the z-up capture frame: +90° about x.
    let up = DQuat::from_rotation_x(std::f64::consts::FRAC_PI_2);
    for t in 0..opts.num_frames {
        let time = t as f64 / opts.fps;
        let mut pose = vec![0.0; 3 * k];
        let z: Vec<f64> = (3..3 + prior.dim())
            .map(|c| opts.amplitude * (std::f64::consts::TAU * freqs[c] * time + phases[c]).sin())
            .collect();
        pose[3..3 + prior.dim()].copy_from_slice(&prior.colour(&z));
        let yaw = DQuat::from_rotation_y(0.6 * time);
        (up * yaw).to_scaled_axis().write_to_slice(&mut pose[..3]);
        poses.push(pose);
        trans.push(DVec3::new(0.8 * time, 0.1 * (time * 2.0).sin(), 0.0));
    }

    let noise =
        Normal::new(0.0, opts.noise.max(0.0)).map_err(|e| MoshError::Input(e.to_string()))?;
    let faces: Vec<usize> = attachments.iter().map(|a| a.face).collect();
    let triangles = crate::energy::MarkerTriangles::new(&body, &faces);
    let mut frames = Vec::with_capacity(opts.num_frames);
    for (pose, tr) in poses.iter().zip(&trans) {
        let at = BodyParams::new(betas.clone(), pose.clone(), *tr);
        let posed = body.posed(&at, &triangles.vertices, false)?;
        let frame = attachments
            .iter()
            .enumerate()
            .map(|(i, a)| {
                let p = a.position(triangles.corners(&posed, i));
                let jitter = DVec3::new(
                    noise.sample(&mut rng),
                    noise.sample(&mut rng),
                    noise.sample(&mut rng),
                );
                (!rng.gen_bool(opts.missing.clamp(0.0, 1.0))).then_some(p + jitter)
            })
            .collect();
        frames.push(frame);
    }
    Ok(SynthSequence {
        betas,
        poses,
        trans,
        latent,
        data: MarkerData {
            labels: labels.to_vec(),
            placements: placements.to_vec(),
            frames,
        },
    })
}

/// Registered meshes for marker selection (Sec 3.7): `subjects` random shapes (β ~ N(0, I))
/// each in `poses` random poses (every body-joint axis drawn from the prior's marginal with
/// half its spread, root at rest), every vertex coordinate perturbed by Gaussian `noise`
/// (metres) to stand for a registration's departure from the model's span.
pub fn registrations(
    model: &Model,
    prior: &PosePrior,
    subjects: usize,
    poses: usize,
    noise: f64,
    seed: u64,
) -> Result<Vec<Vec<DVec3>>, MoshError> {
    let mut rng = StdRng::seed_from_u64(seed);
    let noise = Normal::new(0.0, noise.max(0.0)).map_err(|e| MoshError::Input(e.to_string()))?;
    let spread = prior.marginal_std();
    let k = model.num_joints();
    let mut out = Vec::with_capacity(subjects * poses);
    for _ in 0..subjects {
        let betas: Betas = (0..model.num_betas)
            .map(|_| StandardNormal.sample(&mut rng))
            .collect();
        for _ in 0..poses {
            let mut pose = vec![0.0; 3 * k];
            for (c, p) in pose.iter_mut().enumerate().skip(3).take(prior.dim()) {
                let z: f64 = StandardNormal.sample(&mut rng);
                *p = prior.mean[c - 3] + 0.5 * spread[c - 3] * z;
            }
            let verts = model
                .forward(
                    &BodyParams::new(betas.clone(), pose, DVec3::ZERO),
                    Skinning::Lbs,
                )?
                .vertices;
            out.push(
                verts
                    .iter()
                    .map(|v| {
                        *v + DVec3::new(
                            noise.sample(&mut rng),
                            noise.sample(&mut rng),
                            noise.sample(&mut rng),
                        )
                    })
                    .collect(),
            );
        }
    }
    Ok(out)
}
