//! The fit of Sec 4.6.1: body shape (shared), pose and translation per view, the colour-camera
//! offset, per-vertex albedo and SH light, by block-coordinate solves coarse to fine:
//!
//! 1. initialisation from the data: the floor plane of the background shot gives "up", the
//!    person's depth points give the position, the body faces the camera;
//! 2. rigid stage at 1/4 scale: each view's body is placed on its data and the floor, later
//!    views turned by +`view_step` and by −`view_step` (the protocol fixes the angle, not the
//!    direction), each placement solved, the lower cost kept;
//! 3. body geometry (β, θ, t) at 1/4 scale from the depth points, floor and priors (ρ = 2), the
//!    pose prior stiffened while far-start correspondences are poor;
//! 4. body geometry at 1/2 scale with ρ = 1;
//! 5. albedo and light with the geometry fixed ([`crate::appearance`]), then the colour
//!    offset from the colour term;
//! 6. albedo and light again.
//!
//! Each geometry stage uses the capture halved `halvings` times and adds `levels` Gaussian
//! pyramid levels to its image terms, and moves the [`Unknowns`] it names. The default schedule
//! leaves two terms out of the body solves, for reasons measured on the synthetic benchmark (the
//! crate's BENCHMARKS.md): the colour term, whose Jacobian holds the shading constant and so has
//! its fixed point off the minimum (from the truth it moved the shape 5 → 13 mm), and the
//! rendered-depth image term, which pulled the body off (from a start a metre away, behind the
//! wall). Both stay available per stage ([`GeometryStage::color`],
//! [`GeometryStage::depth_image`], [`Unknowns::All`]).

use std::sync::Arc;
use std::time::Instant;

use bodykit_autodiff::solve::{dogleg, Callback, DoglegOptions, SolveReport, Termination};
use bodykit_autodiff::{Array, ArrayProblem};
use bodykit_smpl::kinematics::axis_angle;
use bodykit_smpl::points::flat;
use bodykit_smpl::rigid::centroid;
use bodykit_smpl::{Betas, BodyParams, Model, Skinning};
use glam::{DMat3, DQuat, DVec3};

use crate::appearance::{solve_appearance, AppearanceProblem, AppearanceWeights};
use crate::energy::{Appearances, GeometryEnergy, Unknowns, Weights};
use crate::error::RgbdError;
use crate::images::Capture;
use crate::points::{depth_points, floor_plane, Plane};

/// A progress callback: `(stage, iteration, max iterations)`; `false` stops the fit.
pub type FitProgress = Arc<dyn Fn(&str, usize, usize) -> bool + Send + Sync>;

/// One geometry stage of the schedule.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GeometryStage {
    /// Times the capture is halved for this stage.
    pub halvings: usize,
    /// Gaussian-pyramid levels of the image terms.
    pub levels: usize,
    /// Robust exponent ρ of the depth term.
    pub rho: f64,
    /// Whether the colour term takes part.
    pub color: bool,
    /// Whether the rendered-depth image term takes part.
    pub depth_image: bool,
    /// What the solve moves.
    pub unknowns: Unknowns,
    /// Stiffness of the pose prior: `Weights::sigma_pose` is divided by it (above 1 early on,
    /// while far-start correspondences are poor, so the pose cannot contort to fit them).
    pub pose_prior: f64,
    /// Dogleg iterations.
    pub max_iter: usize,
}

/// Settings of [`fit`].
#[derive(Clone)]
pub struct FitOptions {
    /// Shape components fitted.
    pub num_betas: usize,
    /// Geometry stages, coarse to fine; an appearance solve precedes each colour stage.
    pub stages: Vec<GeometryStage>,
    /// Halvings of the capture for the appearance solves.
    pub appearance_halvings: usize,
    /// Dogleg iterations of each appearance solve.
    pub appearance_iter: usize,
    /// Weights of the geometry terms.
    pub weights: Weights,
    /// Weights of the appearance terms.
    pub appearance_weights: AppearanceWeights,
    /// Turn of the person between consecutive views (radians; the direction is estimated).
    pub view_step: f64,
    /// Called after every solver iteration.
    pub progress: Option<FitProgress>,
}

impl Default for FitOptions {
    /// The schedule for 640×480 captures: geometry at 160×120 and 320×240 (full resolution
    /// adds seconds and, with 4× the depth points against the same priors, lets weakly seen
    /// joints twist), the offset at 320×240.
    fn default() -> Self {
        let stage = |halvings, rho, unknowns, pose_prior, max_iter| GeometryStage {
            halvings,
            levels: 3,
            rho,
            color: unknowns == Unknowns::Offset,
            depth_image: false,
            unknowns,
            pose_prior,
            max_iter,
        };
        FitOptions {
            num_betas: 10,
            stages: vec![
                stage(2, 2.0, Unknowns::Rigid, 1.0, 10),
                stage(2, 2.0, Unknowns::Body, 5.0, 15),
                stage(1, 1.0, Unknowns::Body, 1.0, 10),
                stage(1, 1.0, Unknowns::Offset, 1.0, 6),
            ],
            appearance_halvings: 1,
            appearance_iter: 8,
            weights: Weights::default(),
            appearance_weights: AppearanceWeights::default(),
            view_step: std::f64::consts::FRAC_PI_4,
            progress: None,
        }
    }
}

impl FitOptions {
    /// A smoke-test schedule: one rigid geometry stage (4 iterations at half resolution, 2
    /// pyramid levels) and a short appearance solve, for tests and quick benches.
    pub fn quick() -> Self {
        FitOptions {
            stages: vec![GeometryStage {
                halvings: 1,
                levels: 2,
                rho: 2.0,
                color: false,
                depth_image: false,
                unknowns: Unknowns::Rigid,
                pose_prior: 1.0,
                max_iter: 4,
            }],
            appearance_halvings: 1,
            appearance_iter: 3,
            ..FitOptions::default()
        }
    }
}

/// Time and solver outcome of one stage.
#[derive(Clone, Debug)]
pub struct StageReport {
    /// The stage's name.
    pub name: String,
    /// Wall time (s).
    pub seconds: f64,
    /// The solver's outcome.
    pub solve: SolveReport,
}

/// The fitted unknowns and how the fit went.
#[derive(Clone, Debug)]
pub struct FitResult {
    /// Shape coefficients β.
    pub betas: Betas,
    /// Per view, `3K` axis-angle values.
    pub poses: Vec<Vec<f64>>,
    /// Per view.
    pub trans: Vec<DVec3>,
    /// Per-vertex albedo and SH light.
    pub appearance: Appearances,
    /// Colour camera translation relative to the depth camera (depth-camera coordinates).
    pub color_offset: DVec3,
    /// The floor of the background shot.
    pub floor: Plane,
    /// Time and outcome of each stage, in order.
    pub stages: Vec<StageReport>,
    /// Whether the progress callback stopped the fit early.
    pub interrupted: bool,
}

impl FitResult {
    /// Posed vertices of view `i`.
    pub fn vertices(&self, model: &Model, i: usize) -> Result<Vec<DVec3>, RgbdError> {
        Ok(model
            .forward(
                &BodyParams::new(self.betas.clone(), self.poses[i].clone(), self.trans[i]),
                Skinning::Lbs,
            )
            .map_err(RgbdError::Model)?
            .vertices)
    }

    /// Writes `betas`, `poses` (views × 3K), `trans`, `albedo` (N × 3), `sh` (9) and
    /// `color_offset` (3) as an `.npz`, atomically.
    pub fn save_npz(&self, path: &std::path::Path) -> Result<(), RgbdError> {
        let f = |v: &[f64]| v.iter().map(|&x| x as f32).collect::<Vec<f32>>();
        let poses: Vec<f64> = self.poses.concat();

        let albedo: Vec<f64> = self.appearance.albedo.concat();
        let (views, k3) = (self.poses.len() as u64, self.poses[0].len() as u64);
        bodykit_io::npz::write_f32_npz(
            path,
            &[
                ("betas", &[self.betas.len() as u64], &f(&self.betas)),
                ("poses", &[views, k3], &f(&poses)),
                ("trans", &[views, 3], &f(flat(&self.trans))),
                (
                    "albedo",
                    &[self.appearance.albedo.len() as u64, 3],
                    &f(&albedo),
                ),
                ("sh", &[9], &f(&self.appearance.sh)),
                ("color_offset", &[3], &f(self.color_offset.as_ref())),
            ],
        )
        .map_err(|e| RgbdError::invalid("fit output", e.to_string()))
    }
}

/// Footpad vertices: within this height of the template's lowest vertex (metres).
const FOOTPAD_HEIGHT: f64 = 0.012;
/// The body centre lies this far behind the visible surface (metres).
const BODY_HALF_DEPTH: f64 = 0.1;
/// First trust radius of the geometry solves (mixed units: β, radians, metres), small enough
/// that the first Gauss–Newton step from a far start does not leap.
const TRUST_RADIUS: f64 = 0.2;
/// SH coefficient 0 (held): uniform brightness 1.
const SH0: f64 = 1.0 / 0.282_094_791_773_878_1;

/// Footpad vertex indices of `model`'s left and right foot (lowest template vertices, split by
/// the sign of x: SMPL's left is +x).
pub fn footpad_vertices(model: &Model) -> [Vec<usize>; 2] {
    let low = model
        .v_template
        .iter()
        .map(|v| v[1])
        .fold(f64::INFINITY, f64::min);
    let pad = |left: bool| {
        (0..model.num_vertices())
            .filter(|&i| {
                let v = model.v_template[i];
                v[1] < low + FOOTPAD_HEIGHT && (v[0] > 0.0) == left
            })
            .collect()
    };
    [pad(true), pad(false)]
}

/// Fits `model` to `capture` from [`initial_estimate`].
pub fn fit(model: &Model, capture: &Capture, opts: &FitOptions) -> Result<FitResult, RgbdError> {
    let started = Instant::now();
    let floor = floor_plane(&capture.cameras.depth, &capture.background)?;
    let start = initial_estimate(model, capture, &floor, opts.num_betas.min(model.num_betas))?;
    run(model, capture, start, floor, started, opts)
}

/// Fits `model` to `capture` from `start` (its β length sets the shape components fitted). A
/// rigid first stage keeps the start's shape and body poses but places each view's body on its
/// data and the floor, turned from the start's root by `k · ±view_step`.
pub fn fit_from(
    model: &Model,
    capture: &Capture,
    start: Estimate,
    opts: &FitOptions,
) -> Result<FitResult, RgbdError> {
    let started = Instant::now();
    let floor = floor_plane(&capture.cameras.depth, &capture.background)?;
    run(model, capture, start, floor, started, opts)
}

fn run(
    model: &Model,
    capture: &Capture,
    start: Estimate,
    floor: Plane,
    started: Instant,
    opts: &FitOptions,
) -> Result<FitResult, RgbdError> {
    let nb = start.betas.len();
    let mut state = start;
    let mut stages = vec![StageReport {
        name: "initialise".into(),
        seconds: started.elapsed().as_secs_f64(),
        solve: SolveReport {
            x: Vec::new(),
            iterations: 0,
            initial_cost: 0.0,
            final_cost: 0.0,
            termination: Termination::ZeroCost,
            evaluations: 0,
        },
    }];
    let feet = footpad_vertices(model);
    let max_halvings = opts
        .stages
        .iter()
        .map(|s| s.halvings)
        .chain([opts.appearance_halvings])
        .max()
        .unwrap_or(0);
    let mut scales = vec![capture.clone()];
    for _ in 0..max_halvings {
        let next = scales[scales.len() - 1].half();
        scales.push(next);
    }
    let mut interrupted = false;
    for (k, stage) in opts.stages.iter().enumerate() {
        if stage.color {
            let report =
                appearance_stage(model, &scales[opts.appearance_halvings], &mut state, opts)?;
            stages.push(report);
        }
        let t = Instant::now();
        let name = format!(
            "geometry {}: {} (1/{})",
            k + 1,
            stage.unknowns.name(),
            1 << stage.halvings
        );
        let mut energy = GeometryEnergy::new(
            model,
            nb,
            scales[stage.halvings].clone(),
            floor,
            feet.clone(),
            state.appearance.clone(),
        )?;
        energy.weights = opts.weights;
        energy.weights.sigma_pose /= stage.pose_prior;
        energy.levels = stage.levels;
        energy.rho = stage.rho;
        energy.use_color = stage.color;
        energy.use_depth_image = stage.depth_image;
        // the capture protocol fixes the turn between views, not its direction: a rigid stage
        // places the bodies turned each way and keeps the better solve
        let starts = if stage.unknowns == Unknowns::Rigid {
            let up = floor.normal;
            let centres: Vec<DVec3> = (0..state.poses.len())
                .map(|i| data_centre(&energy.capture, i, up).0)
                .collect();
            let turns: &[(&str, f64)] = if state.poses.len() > 1 {
                &[(", turn +", 1.0), (", turn −", -1.0)]
            } else {
                &[("", 0.0)]
            };
            turns
                .iter()
                .map(|&(label, sign)| {
                    let start = placed(model, &state, &centres, &floor, sign * opts.view_step)?;
                    Ok((format!("{name}{label}"), start))
                })
                .collect::<Result<Vec<_>, RgbdError>>()?
        } else {
            vec![(name.clone(), state.clone())]
        };
        let mut best: Option<SolveReport> = None;
        for (label, start) in &starts {
            let solve = solve_stage(&energy, stage, &start.geometry_params(), opts, label)?;
            if best
                .as_ref()
                .is_none_or(|b| solve.final_cost < b.final_cost)
            {
                best = Some(solve);
            }
        }
        let solve = best.expect("at least one start");
        state.set_geometry(&solve.x);
        interrupted |= solve.termination == Termination::Interrupted;
        stages.push(StageReport {
            name,
            seconds: t.elapsed().as_secs_f64(),
            solve,
        });
        if interrupted {
            break;
        }
    }
    if !interrupted {
        stages.push(appearance_stage(
            model,
            &scales[opts.appearance_halvings],
            &mut state,
            opts,
        )?);
    }
    Ok(FitResult {
        betas: state.betas,
        poses: state.poses,
        trans: state.trans,
        appearance: state.appearance,
        color_offset: state.offset,
        floor,
        stages,
        interrupted,
    })
}

/// One geometry solve of `stage` from the full unknowns `full`; the report's `x` is the full
/// vector again.
fn solve_stage(
    energy: &GeometryEnergy,
    stage: &GeometryStage,
    full: &[f64],
    opts: &FitOptions,
    name: &str,
) -> Result<SolveReport, RgbdError> {
    let free = energy.free_ranges(stage.unknowns);
    let shapes = free.iter().map(|r| vec![r.len()]).collect();
    let x0: Vec<f64> = free.iter().flat_map(|r| full[r.clone()].to_vec()).collect();
    let build = |x: &[Array]| energy.residuals(&energy.subset_vars(full, &free, x));
    let problem = ArrayProblem::new(shapes, build, &x0)?;
    let mut solve = dogleg(
        &problem,
        &x0,
        &DoglegOptions {
            max_iter: stage.max_iter,
            e_3: 1e-6,
            delta_0: Some(TRUST_RADIUS),
            progress: callback(opts, name, stage.max_iter),
            ..Default::default()
        },
    )?;
    let mut x = full.to_vec();
    let mut values = solve.x.iter();
    for r in &free {
        for v in &mut x[r.clone()] {
            *v = *values.next().expect("one value per free unknown");
        }
    }
    solve.x = x;
    Ok(solve)
}

/// `state` with view `k`'s body turned by `k · step` about the vertical and each body moved
/// onto its view's centre `centres[k]` (from [`data_centre`]) and the floor ([`placement`]), so
/// a start far from the person (a metre) is brought to the data before any correspondence is
/// drawn.
fn placed(
    model: &Model,
    state: &Estimate,
    centres: &[DVec3],
    floor: &Plane,
    step: f64,
) -> Result<Estimate, RgbdError> {
    let mut s = state.clone();
    for (i, &target) in centres.iter().enumerate() {
        let base = DQuat::from_scaled_axis(DVec3::from_slice(&s.poses[i][..3]));
        let turn = DQuat::from_axis_angle(floor.normal, step * i as f64);
        (turn * base)
            .to_scaled_axis()
            .write_to_slice(&mut s.poses[i][..3]);
        let shift = placement(&s.vertices(model, i)?, target, floor);
        s.trans[i] += shift;
    }
    Ok(s)
}

/// The dogleg callback reporting to `opts.progress`.
fn callback(opts: &FitOptions, name: &str, max_iter: usize) -> Callback {
    match &opts.progress {
        Some(p) => {
            let (p, name) = (p.clone(), name.to_string());
            Callback::new(move |pr| p(&name, pr.iteration, max_iter))
        }
        None => Callback::default(),
    }
}

/// Albedo and light at the current geometry.
fn appearance_stage(
    model: &Model,
    capture: &Capture,
    state: &mut Estimate,
    opts: &FitOptions,
) -> Result<StageReport, RgbdError> {
    let t = Instant::now();
    let verts = (0..capture.num_views())
        .map(|i| state.vertices(model, i))
        .collect::<Result<Vec<_>, _>>()?;
    let cam = capture.cameras.color_at(state.offset);
    let problem = AppearanceProblem::new(
        &model.faces,
        &verts,
        &vec![cam; verts.len()],
        &capture.color,
        SH0,
        opts.appearance_weights,
    )?;
    let (appearance, solve) = solve_appearance(&problem, &state.appearance, opts.appearance_iter)?;
    state.appearance = appearance;
    Ok(StageReport {
        name: format!("albedo + light ({} px)", problem.num_samples()),
        seconds: t.elapsed().as_secs_f64(),
        solve,
    })
}

/// The unknowns: a start for [`fit_from`] and the running estimate.
#[derive(Clone, Debug, PartialEq)]
pub struct Estimate {
    /// Shape coefficients β.
    pub betas: Betas,
    /// Per view, `3K` axis-angle values.
    pub poses: Vec<Vec<f64>>,
    /// Per view.
    pub trans: Vec<DVec3>,
    /// Colour camera translation relative to the depth camera (depth-camera coordinates).
    pub offset: DVec3,
    /// Per-vertex albedo and SH light.
    pub appearance: Appearances,
}

impl Estimate {
    fn geometry_params(&self) -> Vec<f64> {
        let mut x = self.betas.to_vec();
        for (p, t) in self.poses.iter().zip(&self.trans) {
            x.extend_from_slice(p);
            x.extend_from_slice(t.as_ref());
        }
        x.extend_from_slice(self.offset.as_ref());
        x
    }

    fn set_geometry(&mut self, x: &[f64]) {
        let nb = self.betas.len();
        self.betas.copy_from_slice(&x[..nb]);
        let mut o = nb;
        for (p, t) in self.poses.iter_mut().zip(&mut self.trans) {
            let k3 = p.len();
            p.copy_from_slice(&x[o..o + k3]);
            *t = DVec3::from_slice(&x[o + k3..]);
            o += k3 + 3;
        }
        self.offset = DVec3::from_slice(&x[o..]);
    }

    fn vertices(&self, model: &Model, i: usize) -> Result<Vec<DVec3>, RgbdError> {
        Ok(model
            .forward(
                &BodyParams::new(self.betas.clone(), self.poses[i].clone(), self.trans[i]),
                Skinning::Lbs,
            )
            .map_err(RgbdError::Model)?
            .vertices)
    }
}

/// Per-coordinate median of view `i`'s person points (robust to scene pixels that pass the
/// person mask).
fn person_median(capture: &Capture, i: usize) -> DVec3 {
    let mask = capture.person_mask(i);
    let pts = depth_points(&capture.cameras.depth, &capture.depth[i], |p| mask[p]);
    let median = |a: usize| {
        let mut v: Vec<f64> = pts.iter().map(|p| p[a]).collect();
        v.sort_by(f64::total_cmp);
        v.get(v.len() / 2).copied().unwrap_or(0.0)
    };
    DVec3::new(median(0), median(1), median(2))
}

/// Where view `i`'s body centre should be, and the horizontal direction from there to the
/// camera: the person's median point moved [`BODY_HALF_DEPTH`] behind the visible surface.
fn data_centre(capture: &Capture, i: usize, up: DVec3) -> (DVec3, DVec3) {
    let median = person_median(capture, i);
    let to_cam = capture.cameras.depth.centre() - median;
    let facing = (to_cam - up * to_cam.dot(up)).normalize_or(DVec3::Z);
    (median - facing * BODY_HALF_DEPTH, facing)
}

/// The translation that moves `vertices` horizontally onto `centre` and vertically onto the
/// floor (lowest vertex on it).
fn placement(vertices: &[DVec3], centre: DVec3, floor: &Plane) -> DVec3 {
    let up = floor.normal;
    let mean = centroid(vertices);
    let lowest = vertices
        .iter()
        .map(|p| floor.distance(*p))
        .fold(f64::INFINITY, f64::min);
    let across = centre - mean;
    across - up * (across.dot(up) + lowest)
}

/// The data-driven start: mean shape, rest pose standing on the background's floor facing the
/// camera, centred on each view's person points.
pub fn initial_estimate(
    model: &Model,
    capture: &Capture,
    floor: &Plane,
    nb: usize,
) -> Result<Estimate, RgbdError> {
    let up = floor.normal;
    let k3 = 3 * model.num_joints();
    let mut poses = Vec::new();
    let mut trans = Vec::new();
    for i in 0..capture.num_views() {
        let (centre, facing) = data_centre(capture, i, up);
        let rot = DMat3::from_cols(up.cross(facing), up, facing);
        let mut pose = vec![0.0; k3];
        axis_angle(&rot).write_to_slice(&mut pose[..3]);
        let out = model
            .forward(
                &BodyParams::new(Betas::zeros(nb), pose.clone(), DVec3::ZERO),
                Skinning::Lbs,
            )
            .map_err(RgbdError::Model)?;
        poses.push(pose);
        trans.push(placement(&out.vertices, centre, floor));
    }
    let n = model.num_vertices();
    Ok(Estimate {
        betas: Betas::zeros(nb),
        poses,
        trans,
        offset: capture.cameras.color_offset_guess,
        appearance: Appearances {
            albedo: vec![[0.5; 3]; n],
            sh: {
                let mut sh = [0.0; 9];
                sh[0] = SH0;
                sh
            },
        },
    })
}
