//! The fit of Sec 4.6.1: body shape (shared), pose and translation per view, the colour-camera
//! offset, per-vertex albedo and SH light, by alternating two solves coarse to fine:
//!
//! 1. initialisation from the data: the floor plane of the background shot gives "up", the
//!    person's depth points give the position, the body faces the camera, later views are
//!    turned by ±`view_step` (the sign with the lower rendered-depth energy);
//! 2. rigid, then full geometry at a coarse scale from the depth points, floor and priors
//!    (ρ = 2);
//! 3. albedo and light with the geometry fixed ([`crate::rgbd::appearance`]);
//! 4. geometry at finer scales with the colour term and the offset, ρ annealed to 1;
//! 5. albedo and light again at the finest geometry.
//!
//! Each geometry stage uses the capture halved `halvings` times and adds `levels` Gaussian
//! pyramid levels to its image terms. The rendered-depth image term is optional per stage
//! ([`GeometryStage::depth_image`]); the default schedule leaves it out of the solves (on the
//! synthetic benchmark it pulled the body off, see the crate's BENCHMARKS.md) and uses it to
//! choose the turn direction.

use std::sync::Arc;
use std::time::Instant;

use bodykit_autodiff::rotation::axis_angle_from_matrix;
use bodykit_autodiff::solve::{dogleg, Callback, DoglegOptions, SolveReport, Termination};
use bodykit_autodiff::{Array, ArrayProblem};
use bodykit_smpl::{Model, Skinning};

use crate::rgbd::appearance::{solve_appearance, AppearanceProblem, AppearanceWeights};
use crate::rgbd::energy::{Appearances, GeometryEnergy, Weights};
use crate::rgbd::images::Capture;
use crate::rgbd::points::{camera_centre, depth_points, floor_plane, Plane};
use crate::DrError;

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
    /// Whether the colour term and the offset take part.
    pub color: bool,
    /// Whether the rendered-depth image term takes part.
    pub depth_image: bool,
    /// Whether only the root rotation and translation of each view move (shape, body pose
    /// and offset held).
    pub rigid: bool,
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
    pub weights: Weights,
    pub appearance_weights: AppearanceWeights,
    /// Turn of the person between consecutive views (radians; the direction is estimated).
    pub view_step: f64,
    /// Called after every solver iteration.
    pub progress: Option<FitProgress>,
}

impl Default for FitOptions {
    /// The schedule for 640×480 captures: geometry at 80×60, 160×120 and 320×240.
    fn default() -> Self {
        let stage = |halvings, levels, rho, color, rigid, max_iter| GeometryStage {
            halvings,
            depth_image: false,
            levels,
            rho,
            color,
            rigid,
            max_iter,
        };
        FitOptions {
            num_betas: 10,
            stages: vec![
                stage(2, 3, 2.0, false, true, 10),
                stage(2, 3, 2.0, false, false, 15),
                stage(1, 3, 1.5, true, false, 10),
                stage(0, 2, 1.0, true, false, 6),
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
                rigid: true,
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
    pub name: String,
    pub seconds: f64,
    pub solve: SolveReport,
}

/// The fitted unknowns and how the fit went.
#[derive(Clone, Debug)]
pub struct FitResult {
    pub betas: Vec<f64>,
    /// Per view, `3K` axis-angle values.
    pub poses: Vec<Vec<f64>>,
    /// Per view.
    pub trans: Vec<[f64; 3]>,
    pub appearance: Appearances,
    /// Colour camera translation relative to the depth camera (depth-camera coordinates).
    pub color_offset: [f64; 3],
    /// The floor of the background shot.
    pub floor: Plane,
    pub stages: Vec<StageReport>,
    /// Whether the progress callback stopped the fit early.
    pub interrupted: bool,
}

impl FitResult {
    /// Posed vertices of view `i`.
    pub fn vertices(&self, model: &Model, i: usize) -> Result<Vec<[f64; 3]>, DrError> {
        Ok(model
            .forward(&self.betas, &self.poses[i], self.trans[i], Skinning::Lbs)
            .map_err(|e| DrError::invalid("body model", e.to_string()))?
            .vertices)
    }

    /// Writes `betas`, `poses` (views × 3K), `trans`, `albedo` (N × 3), `sh` (9) and
    /// `color_offset` (3) as an `.npz`, atomically.
    pub fn save_npz(&self, path: &std::path::Path) -> Result<(), DrError> {
        let f = |v: &[f64]| v.iter().map(|&x| x as f32).collect::<Vec<f32>>();
        let poses: Vec<f64> = self.poses.concat();
        let trans: Vec<f64> = self.trans.concat();
        let albedo: Vec<f64> = self.appearance.albedo.concat();
        let (views, k3) = (self.poses.len() as u64, self.poses[0].len() as u64);
        bodykit_smpl::npz::write_f32_npz(
            path,
            &[
                ("betas", &[self.betas.len() as u64], &f(&self.betas)),
                ("poses", &[views, k3], &f(&poses)),
                ("trans", &[views, 3], &f(&trans)),
                (
                    "albedo",
                    &[self.appearance.albedo.len() as u64, 3],
                    &f(&albedo),
                ),
                ("sh", &[9], &f(&self.appearance.sh)),
                ("color_offset", &[3], &f(&self.color_offset)),
            ],
        )
        .map_err(|e| DrError::invalid("fit output", e.to_string()))
    }
}

/// Mean distance (metres) between the rest-pose bodies of shapes `a` and `b` (missing
/// components are 0): the shape error of the benchmark.
pub fn shape_v2v(model: &Model, a: &[f64], b: &[f64]) -> Result<f64, DrError> {
    let rest = |beta: &[f64]| {
        model
            .forward(
                beta,
                &vec![0.0; 3 * model.num_joints()],
                [0.0; 3],
                Skinning::Lbs,
            )
            .map(|o| o.vertices)
            .map_err(|e| DrError::invalid("body model", e.to_string()))
    };
    let (va, vb) = (rest(a)?, rest(b)?);
    Ok(bodykit_smpl::kinematics::mean_distance(&va, &vb))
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

/// Footpad vertex indices of `model` (lowest template vertices).
pub fn footpad_vertices(model: &Model) -> Vec<usize> {
    let low = model
        .v_template
        .iter()
        .map(|v| v[1])
        .fold(f64::INFINITY, f64::min);
    (0..model.num_vertices())
        .filter(|&i| model.v_template[i][1] < low + FOOTPAD_HEIGHT)
        .collect()
}

/// Fits `model` to `capture` from [`initial_estimate`].
pub fn fit(model: &Model, capture: &Capture, opts: &FitOptions) -> Result<FitResult, DrError> {
    let started = Instant::now();
    let floor = floor_plane(&capture.cameras.depth, &capture.background)?;
    let start = initial_estimate(model, capture, &floor, opts.num_betas.min(model.num_betas))?;
    run(model, capture, start, floor, started, opts)
}

/// Fits `model` to `capture` from `start` (its β length sets the shape components fitted).
pub fn fit_from(
    model: &Model,
    capture: &Capture,
    start: Estimate,
    opts: &FitOptions,
) -> Result<FitResult, DrError> {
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
) -> Result<FitResult, DrError> {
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
    let mut appearance_done = false;
    for (k, stage) in opts.stages.iter().enumerate() {
        if stage.color && !appearance_done {
            let report =
                appearance_stage(model, &scales[opts.appearance_halvings], &mut state, opts)?;
            stages.push(report);
            appearance_done = true;
        }
        let t = Instant::now();
        let name = format!("geometry {} (1/{})", k + 1, 1 << stage.halvings);
        let mut energy = GeometryEnergy::new(
            model,
            nb,
            scales[stage.halvings].clone(),
            floor,
            feet.clone(),
            state.appearance.clone(),
        )?;
        energy.weights = opts.weights;
        energy.levels = stage.levels;
        energy.rho = stage.rho;
        energy.use_color = stage.color;
        energy.use_depth_image = stage.depth_image;
        if stage.rigid {
            energy.use_depth_image = true;
            choose_turn(&energy, &mut state, &floor, opts.view_step)?;
            energy.use_depth_image = stage.depth_image;
        }
        let full = state.geometry_params();
        let (shapes, x0) = if stage.rigid {
            energy.rigid_shapes(&full)
        } else {
            (energy.shapes(), full.clone())
        };
        let build = |x: &[Array]| {
            if stage.rigid {
                energy.residuals(&energy.rigid_vars(&full, x)?)
            } else {
                energy.residuals(x)
            }
        };
        let problem = ArrayProblem::new(shapes, build, &x0).map_err(DrError::from)?;
        let mut solve = dogleg(
            &problem,
            &x0,
            &DoglegOptions {
                max_iter: stage.max_iter,
                e_3: 1e-6,
                delta_0: Some(TRUST_RADIUS),
                progress: callback(opts, &name, stage.max_iter),
                ..Default::default()
            },
        )?;
        if stage.rigid {
            solve.x = energy.rigid_full(&full, &solve.x);
        }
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

/// Sets view `k`'s body to face the camera turned by `k · step` about the vertical, the sign
/// of the turn (the capture protocol fixes the angle, not the direction) chosen by the lower
/// energy (`energy` should include the rendered-depth term: its silhouettes tell the turn
/// better than point distances). Each body turns about its own centre.
fn choose_turn(
    energy: &GeometryEnergy,
    state: &mut Estimate,
    floor: &Plane,
    step: f64,
) -> Result<(), DrError> {
    let up = glam::DVec3::from_array(floor.normal);
    let turned = |sign: f64| -> Result<Estimate, DrError> {
        let mut s = state.clone();
        for i in 1..s.poses.len() {
            let base = glam::DQuat::from_scaled_axis(glam::DVec3::from_slice(&s.poses[i][..3]));
            let centre = s.vertices_centroid(energy, i)?;
            let turn = glam::DQuat::from_axis_angle(up, sign * step * i as f64);
            s.poses[i][..3].copy_from_slice(&(turn * base).to_scaled_axis().to_array());
            let moved = s.vertices_centroid(energy, i)?;
            s.trans[i] = (glam::DVec3::from_array(s.trans[i]) + (centre - moved)).to_array();
        }
        Ok(s)
    };
    let cost = |s: &Estimate| -> Result<f64, DrError> {
        let x = s.geometry_params();
        let vars: Vec<Array> = energy
            .shapes()
            .iter()
            .scan(0, |o, sh| {
                let n: usize = sh.iter().product();
                *o += n;
                Some(Array::vector(x[*o - n..*o].to_vec()))
            })
            .collect();
        let r = energy.residuals(&vars)?;
        Ok(r.value().iter().map(|v| v * v).sum())
    };
    let (plus, minus) = (turned(1.0)?, turned(-1.0)?);
    *state = if cost(&plus)? <= cost(&minus)? {
        plus
    } else {
        minus
    };
    Ok(())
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
) -> Result<StageReport, DrError> {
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
    pub betas: Vec<f64>,
    /// Per view, `3K` axis-angle values.
    pub poses: Vec<Vec<f64>>,
    /// Per view.
    pub trans: Vec<[f64; 3]>,
    /// Colour camera translation relative to the depth camera (depth-camera coordinates).
    pub offset: [f64; 3],
    pub appearance: Appearances,
}

impl Estimate {
    fn geometry_params(&self) -> Vec<f64> {
        let mut x = self.betas.clone();
        for (p, t) in self.poses.iter().zip(&self.trans) {
            x.extend_from_slice(p);
            x.extend_from_slice(t);
        }
        x.extend_from_slice(&self.offset);
        x
    }

    fn set_geometry(&mut self, x: &[f64]) {
        let nb = self.betas.len();
        self.betas.copy_from_slice(&x[..nb]);
        let mut o = nb;
        for (p, t) in self.poses.iter_mut().zip(&mut self.trans) {
            let k3 = p.len();
            p.copy_from_slice(&x[o..o + k3]);
            t.copy_from_slice(&x[o + k3..o + k3 + 3]);
            o += k3 + 3;
        }
        self.offset.copy_from_slice(&x[o..o + 3]);
    }

    fn vertices_centroid(&self, energy: &GeometryEnergy, i: usize) -> Result<glam::DVec3, DrError> {
        let v = self.vertices(energy.model(), i)?;
        Ok(v.iter()
            .fold(glam::DVec3::ZERO, |a, p| a + glam::DVec3::from_array(*p))
            / v.len() as f64)
    }

    fn vertices(&self, model: &Model, i: usize) -> Result<Vec<[f64; 3]>, DrError> {
        Ok(model
            .forward(&self.betas, &self.poses[i], self.trans[i], Skinning::Lbs)
            .map_err(|e| DrError::invalid("body model", e.to_string()))?
            .vertices)
    }
}

/// The data-driven start: mean shape, rest pose standing on the background's floor facing the
/// camera, centred on each view's person points.
pub fn initial_estimate(
    model: &Model,
    capture: &Capture,
    floor: &Plane,
    nb: usize,
) -> Result<Estimate, DrError> {
    let cam = &capture.cameras.depth;
    let centre = glam::DVec3::from_array(camera_centre(cam));
    let up = glam::DVec3::from_array(floor.normal);
    let k3 = 3 * model.num_joints();
    let mut poses = Vec::new();
    let mut trans = Vec::new();
    for i in 0..capture.num_views() {
        let mask = capture.person_mask(i);
        let pts = depth_points(cam, &capture.depth[i], |p| mask[p]);
        // per-coordinate median: robust to scene pixels that pass the person mask
        let median = |a: usize| {
            let mut v: Vec<f64> = pts.iter().map(|p| p[a]).collect();
            v.sort_by(f64::total_cmp);
            v.get(v.len() / 2).copied().unwrap_or(0.0)
        };
        let mean = glam::DVec3::new(median(0), median(1), median(2));
        let to_cam = centre - mean;
        let facing = (to_cam - up * to_cam.dot(up)).normalize_or(glam::DVec3::Z);
        // model axes: y up, z forward
        let rot = glam::DMat3::from_cols(up.cross(facing), up, facing);
        let root = axis_angle_from_matrix(&rot.transpose().to_cols_array());
        let mut pose = vec![0.0; k3];
        pose[..3].copy_from_slice(&root);
        let out = model
            .forward(&vec![0.0; nb], &pose, [0.0; 3], Skinning::Lbs)
            .map_err(|e| DrError::invalid("body model", e.to_string()))?;
        let body_mean = out
            .vertices
            .iter()
            .fold(glam::DVec3::ZERO, |a, p| a + glam::DVec3::from_array(*p))
            / out.vertices.len() as f64;
        let lowest = out
            .vertices
            .iter()
            .map(|p| floor.distance(*p))
            .fold(f64::INFINITY, f64::min);
        // centre behind the visible surface, then feet down onto the floor
        let mut t = mean - facing * BODY_HALF_DEPTH - body_mean;
        let feet = lowest + glam::DVec3::from_array(floor.normal).dot(t);
        t -= up * feet;
        poses.push(pose);
        trans.push(t.to_array());
    }
    let n = model.num_vertices();
    Ok(Estimate {
        betas: vec![0.0; nb],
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
