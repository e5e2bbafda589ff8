//! Synthetic Kinect-like RGB-D captures of known bodies: the benchmark data of thesis Sec 4.6.1
//! (issue #9). A default-model body with random β stands in an A/T-pose on a floor in front of
//! a wall and turns between views (45° apart) in front of a fixed depth camera; a colour camera
//! sits at a known offset from it. Images come from the crate's own renderer (SH-lit per-vertex
//! albedo, camera-space depth), depth gets Kinect-like noise, and the ground truth comes along.
//!
//! Conventions (those of `bodykit fit rgbd`'s `CAM.json`): world y up, floor `y = 0`, the body
//! faces +z towards the camera before turning; `rt`/`t` map world to the depth camera; the colour
//! camera has the same rotation and translation `t + color_offset` (`x_color = R x + t + offset`),
//! its own intrinsics and distortion. SH lighting acts on world-space normals.

use std::f64::consts::PI;
use std::path::Path;

use bodykit_smpl::measure::{measure_shape, Measurements};
use bodykit_smpl::points::flat;
use bodykit_smpl::{Betas, BodyParams, Model, Skinning};
use glam::{DMat3, DQuat, DVec3};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Normal, StandardNormal};
use serde_json::json;

use bodykit_dr::camera::{CameraFile, RgbdCameras};
use bodykit_dr::render::{Attributes, Background, Renderer};
use bodykit_dr::{Camera, Image, Light, Rasterizer, SphericalHarmonics};

use crate::error::RgbdError;
use crate::images::{Capture, Names};

/// Kinect-like depth noise: Gaussian with `σ = sigma_per_m2 · z²`, quantised to `quantum`, plus
/// missing pixels (random dropout and dropout at depth discontinuities, where the IR pattern is
/// shadowed). Missing pixels read 0.
#[derive(Clone, Debug, PartialEq)]
pub struct DepthNoise {
    /// Depth-dependent σ in metres per metre² (Khoshelham & Elberink 2012: ≈ 1.4e-3 for a Kinect v1).
    pub sigma_per_m2: f64,
    /// Quantisation step in metres (the 16-bit PNGs store millimetres).
    pub quantum: f64,
    /// Probability that any valid pixel goes missing.
    pub dropout: f64,
    /// A pixel next to a depth jump larger than this (metres) is an edge pixel...
    pub edge_jump: f64,
    /// ... and goes missing with this probability.
    pub edge_dropout: f64,
}

impl Default for DepthNoise {
    fn default() -> Self {
        DepthNoise {
            sigma_per_m2: 1.5e-3,
            quantum: 1e-3,
            dropout: 0.01,
            edge_jump: 0.05,
            edge_dropout: 0.5,
        }
    }
}

impl DepthNoise {
    /// No noise, no missing pixels, no quantisation (for tests of the geometry).
    pub fn none() -> Self {
        DepthNoise {
            sigma_per_m2: 0.0,
            quantum: 0.0,
            dropout: 0.0,
            edge_jump: f64::INFINITY,
            edge_dropout: 0.0,
        }
    }

    /// Standard deviation of the depth noise at depth `z` (metres).
    pub fn sigma(&self, z: f64) -> f64 {
        self.sigma_per_m2 * z * z
    }

    /// A noisy copy of the 1-channel depth image `depth` (metres, 0 = no data).
    pub fn apply(&self, depth: &Image, rng: &mut impl Rng) -> Result<Image, RgbdError> {
        if depth.channels != 1 {
            return Err(RgbdError::invalid(
                "depth image",
                format!("needs 1 channel, found {}", depth.channels),
            ));
        }
        let (w, h) = (depth.width, depth.height);
        let at = |x: usize, y: usize| depth.data[y * w + x];
        let mut out = depth.clone();
        for y in 0..h {
            for x in 0..w {
                let z = at(x, y);
                let p = y * w + x;
                if !(z > 0.0 && z.is_finite()) {
                    out.data[p] = 0.0;
                    continue;
                }
                let edge = [(-1, 0), (1, 0), (0, -1), (0, 1)].iter().any(|&(dx, dy)| {
                    let (nx, ny) = (x as isize + dx, y as isize + dy);
                    (0..w as isize).contains(&nx)
                        && (0..h as isize).contains(&ny)
                        && (at(nx as usize, ny as usize) - z).abs() > self.edge_jump
                });
                let drop = if edge { self.edge_dropout } else { 0.0 };
                // two draws always, so the noise of a pixel does not depend on its neighbours
                let (u, g): (f64, f64) = (rng.gen(), StandardNormal.sample(rng));
                if u < self.dropout.max(drop) {
                    out.data[p] = 0.0;
                    continue;
                }
                let noisy = z + self.sigma(z) * g;
                out.data[p] = if self.quantum > 0.0 {
                    (noisy / self.quantum).round() * self.quantum
                } else {
                    noisy
                };
            }
        }
        Ok(out)
    }
}

/// What to synthesise.
#[derive(Clone, Debug)]
pub struct SynthOptions {
    /// Seed of every random choice (shape, pose, albedo, lighting, offset, noise).
    pub seed: u64,
    /// Number of views; view `k` turns the body by `k · view_step` about the vertical.
    pub num_views: usize,
    /// Turn between consecutive views (radians; the thesis: 45°).
    pub view_step: f64,
    /// Standard deviation of each of the first `num_random_betas` shape coefficients.
    pub beta_sigma: f64,
    /// How many leading β are random (the rest are 0).
    pub num_random_betas: usize,
    /// Depth camera (intrinsics, distortion, size; extrinsics are set by the synthesiser).
    pub depth_camera: Camera,
    /// Colour camera intrinsics, distortion and size.
    pub color_camera: Camera,
    /// Depth noise model.
    pub noise: DepthNoise,
    /// σ of the Gaussian colour noise per channel (values in [0, 1]).
    pub color_noise: f64,
}

impl Default for SynthOptions {
    /// Kinect-v1-like: depth 640×480 (58° × 45° field of view), colour 640×480 (63° × 49°), both
    /// with a little distortion, two views 45° apart.
    fn default() -> Self {
        SynthOptions {
            seed: 0,
            num_views: 2,
            view_step: 45f64.to_radians(),
            beta_sigma: 0.7,
            num_random_betas: 10,
            depth_camera: Camera {
                fx: 580.0,
                fy: 580.5,
                cx: 319.2,
                cy: 239.6,
                dist: [-0.03, 0.01, 0.0005, -0.0003, 0.0],
                ..Camera::pinhole(580.0, 640, 480)
            },
            color_camera: Camera {
                fx: 525.0,
                fy: 524.0,
                cx: 319.3,
                cy: 240.6,
                dist: [0.08, -0.15, 0.001, 0.0005, 0.05],
                ..Camera::pinhole(525.0, 640, 480)
            },
            noise: DepthNoise::default(),
            color_noise: 0.01,
        }
    }
}

/// The known state behind a capture (the keys of `FIT.npz` plus the scene).
#[derive(Clone, Debug, PartialEq)]
pub struct Truth {
    /// Shape β (all of the model's components).
    pub betas: Betas,
    /// Axis-angle pose per view (3K values each, root first).
    pub poses: Vec<Vec<f64>>,
    /// Translation per view (metres).
    pub trans: Vec<DVec3>,
    /// Per-vertex RGB albedo of the body.
    pub albedo: Vec<[f64; 3]>,
    /// SH lighting coefficients (world-space normals, white light).
    pub sh: [f64; 9],
    /// Colour camera translation minus the depth camera's (`t_color = t + color_offset`).
    pub color_offset: DVec3,
    /// The floor plane `n · x + d = 0` (world; `[0, 1, 0, 0]`).
    pub floor: [f64; 4],
    /// Body measurements of β in the rest pose ([`measure_shape`]).
    pub measurements: Measurements,
}

/// A synthetic subject: its capture as the fit reads it and the truth behind it.
#[derive(Clone, Debug)]
pub struct Subject {
    /// RGB per view (values in [0, 1]), noisy depth per view (metres, multiples of the noise
    /// quantum, 0 = missing), the noisy background depth, and the cameras: the colour camera at
    /// offset 0 with the fit's starting guess beside it.
    pub capture: Capture,
    /// Colour of the scene without the person (written beside the capture; the fit ignores it).
    pub background_color: Image,
    /// Ground truth.
    pub truth: Truth,
}

/// SMPL joint indices used to pose the body (the default model has SMPL's 24 joints).
const L_HIP: usize = 1;
const R_HIP: usize = 2;
const L_KNEE: usize = 4;
const R_KNEE: usize = 5;
const SPINE: [usize; 3] = [3, 6, 9];
const NECK: usize = 12;
const L_SHOULDER: usize = 16;
const R_SHOULDER: usize = 17;
const L_ELBOW: usize = 18;
const R_ELBOW: usize = 19;

/// Depth camera centre (world) and the point it looks at: 3 m in front of the body, 1 m high,
/// so that bodies up to 2.2 m tall and 0.5 m of floor in front of them are in view.
const CAMERA_CENTRE: DVec3 = DVec3::new(0.0, 1.0, 3.0);
const CAMERA_TARGET: DVec3 = DVec3::new(0.0, 0.95, 0.0);
/// Floor extent (x, z) and the wall behind the body (z, height), metres.
const ROOM_X: f64 = 3.0;
const FLOOR_Z: [f64; 2] = [-1.5, 2.0];
const WALL_HEIGHT: f64 = 3.0;

/// Synthesises one capture of a random body with `model` (24 SMPL joints), drawing with
/// `rasterizer`.
pub fn synthesize(
    model: &Model,
    rasterizer: Box<dyn Rasterizer + Send + Sync>,
    opts: &SynthOptions,
) -> Result<Subject, RgbdError> {
    if model.num_joints() != 24 {
        return Err(RgbdError::invalid(
            "model",
            format!("expected SMPL's 24 joints, found {}", model.num_joints()),
        ));
    }
    if opts.num_views == 0 {
        return Err(RgbdError::invalid("views", "need at least one view"));
    }
    let mut rng = StdRng::seed_from_u64(opts.seed);
    let betas = Betas::from(random_betas(model.num_betas, opts, &mut rng));
    let arm_raise = rng.gen_range(0.0..40f64.to_radians());
    let yaw0 = rng.gen_range(-10f64..10.0).to_radians();
    let mut poses = Vec::new();
    let mut trans = Vec::new();
    let mut bodies = Vec::new();
    for k in 0..opts.num_views {
        let pose = random_pose(arm_raise, yaw0 + k as f64 * opts.view_step, &mut rng);
        let step = Normal::new(0.0, 0.05).expect("σ > 0");
        let out = model
            .forward(
                &BodyParams::new(betas.clone(), pose.clone(), DVec3::ZERO),
                Skinning::Lbs,
            )
            .map_err(RgbdError::Model)?;
        // feet on the floor, the body near the origin
        let min_y = out
            .vertices
            .iter()
            .map(|v| v.y)
            .fold(f64::INFINITY, f64::min);
        let t = DVec3::new(step.sample(&mut rng), -min_y, step.sample(&mut rng));
        let verts: Vec<DVec3> = out.vertices.iter().map(|&v| v + t).collect();
        poses.push(pose);
        trans.push(t);
        bodies.push(verts);
    }
    let measurements = measure_shape(model, &betas).map_err(RgbdError::Model)?;
    let albedo = body_albedo(model, &mut rng);
    let sh = [
        rng.gen_range(2.2..2.6),
        rng.gen_range(0.3..0.6),
        rng.gen_range(0.4..0.7),
        rng.gen_range(-0.3..0.3),
        rng.gen_range(-0.1..0.1),
        0.0,
        rng.gen_range(-0.15..0.0),
        0.0,
        0.0,
    ];
    let offset_guess = DVec3::new(-0.025, 0.0, 0.0);
    let jitter = Normal::new(0.0, 0.005).expect("σ > 0");
    let mut draw = || jitter.sample(&mut rng);
    let color_offset = offset_guess + DVec3::new(draw(), draw(), draw());

    let (depth_camera, color_camera) = cameras(opts, color_offset);
    let room = Room::new(&mut rng);
    let light = SphericalHarmonics {
        coeffs: sh,
        color: [1.0; 3],
    };
    let mut renderer = Renderer::new(room.faces.clone(), rasterizer);
    let mut shot = |verts: &[DVec3], faces: &[[u32; 3]], albedo: &[[f64; 3]], rng: &mut StdRng| {
        renderer.faces = faces.to_vec();
        let colors = light.shade(verts, faces, albedo, false)?.colors.concat();
        renderer.background = Background::Constant(vec![0.0]);
        let mut color = renderer
            .render(
                &color_camera,
                verts,
                Attributes::PerVertex {
                    values: &colors,
                    channels: 3,
                },
            )?
            .image;
        let noise = Normal::new(0.0, opts.color_noise.max(0.0)).expect("σ ≥ 0");
        for c in &mut color.data {
            *c = (*c + noise.sample(rng)).clamp(0.0, 1.0);
        }
        let depth = renderer
            .render(&depth_camera, verts, Attributes::Depth)?
            .image;
        Ok::<_, RgbdError>((color, opts.noise.apply(&depth, rng)?))
    };
    let mut color = Vec::new();
    let mut depth = Vec::new();
    for body in &bodies {
        let scene = room.with_body(body, &model.faces, &albedo);
        let (c, d) = shot(&scene.verts, &scene.faces, &scene.albedo, &mut rng)?;
        color.push(c);
        depth.push(d);
    }
    let (background_color, background_depth) =
        shot(&room.verts, &room.faces, &room.albedo, &mut rng)?;
    let cameras = RgbdCameras {
        color: Camera {
            t: depth_camera.t,
            ..color_camera
        },
        depth: depth_camera,
        color_offset_guess: offset_guess,
    };
    let capture = Capture::new(color, depth, background_depth, cameras, &Names::default())?;
    Ok(Subject {
        capture,
        background_color,
        truth: Truth {
            betas,
            poses,
            trans,
            albedo,
            sh,
            color_offset,
            floor: [0.0, 1.0, 0.0, 0.0],
            measurements,
        },
    })
}

/// β ~ N(0, σ²) on the leading components, clamped to ±2.5σ, zero on the rest.
fn random_betas(num_betas: usize, opts: &SynthOptions, rng: &mut StdRng) -> Vec<f64> {
    let s = opts.beta_sigma;
    (0..num_betas)
        .map(|i| {
            let g: f64 = StandardNormal.sample(rng);
            if i < opts.num_random_betas {
                (s * g).clamp(-2.5 * s, 2.5 * s)
            } else {
                0.0
            }
        })
        .collect()
}

/// A standing A/T-pose: the rest pose (an A-pose) with both arms raised by `arm_raise`, the
/// body turned by `yaw`, and a few degrees of per-view jitter on spine, neck, arms and legs.
fn random_pose(arm_raise: f64, yaw: f64, rng: &mut StdRng) -> Vec<f64> {
    let deg = |d: f64| d.to_radians();
    let mut jitter = |sigma_deg: f64| -> f64 {
        let g: f64 = StandardNormal.sample(rng);
        deg(sigma_deg) * g
    };
    let mut pose = vec![0.0; 72];
    let mut set = |j: usize, r: [f64; 3]| pose[3 * j..3 * j + 3].copy_from_slice(&r);
    set(0, [0.0, yaw, 0.0]);
    for j in SPINE {
        set(j, [jitter(2.0), jitter(2.0), jitter(1.0)]);
    }
    set(NECK, [jitter(3.0), jitter(3.0), 0.0]);
    set(L_SHOULDER, [0.0, jitter(3.0), arm_raise + jitter(3.0)]);
    set(R_SHOULDER, [0.0, jitter(3.0), -arm_raise + jitter(3.0)]);
    set(L_ELBOW, [0.0, -jitter(5.0).abs(), 0.0]);
    set(R_ELBOW, [0.0, jitter(5.0).abs(), 0.0]);
    set(L_HIP, [jitter(2.0), 0.0, deg(3.0) + jitter(1.0)]);
    set(R_HIP, [jitter(2.0), 0.0, -deg(3.0) + jitter(1.0)]);
    set(L_KNEE, [jitter(1.5).abs(), 0.0, 0.0]);
    set(R_KNEE, [jitter(1.5).abs(), 0.0, 0.0]);
    pose
}

/// Clothing-like per-vertex albedo from each vertex's dominant joint: skin on head and hands,
/// a striped shirt, trousers and shoes of random colours, with a few percent per-vertex variation.
fn body_albedo(model: &Model, rng: &mut StdRng) -> Vec<[f64; 3]> {
    let k = model.num_joints();
    let tone = rng.gen_range(0.45..0.85);
    let skin = [tone, 0.8 * tone, 0.65 * tone];
    let mut colour =
        |lo: f64, hi: f64| -> [f64; 3] { std::array::from_fn(|_| rng.gen_range(lo..hi)) };
    let shirt = colour(0.2, 0.8);
    let trousers = colour(0.1, 0.45);
    let shoes = colour(0.05, 0.2);
    let stripe = rng.gen_range(0.04..0.08);
    (0..model.num_vertices())
        .map(|v| {
            let w = &model.weights[v * k..(v + 1) * k];
            let joint = (0..k).max_by(|&a, &b| w[a].total_cmp(&w[b])).unwrap_or(0);
            let y = model.v_template[v][1];
            let base = match joint {
                12 | 15 | 20..=23 => skin,
                3 | 6 | 9 | 13 | 14 | 16..=19 => {
                    let s = if (y / stripe).floor() as i64 % 2 == 0 {
                        1.0
                    } else {
                        0.7
                    };
                    shirt.map(|c| c * s)
                }
                0 | 1 | 2 | 4 | 5 => trousers,
                _ => shoes,
            };
            let vary = rng.gen_range(0.95..1.05);
            base.map(|c| (c * vary).clamp(0.0, 1.0))
        })
        .collect()
}

/// The depth camera looking from [`CAMERA_CENTRE`] at [`CAMERA_TARGET`] and the colour camera
/// offset from it.
fn cameras(opts: &SynthOptions, offset: DVec3) -> (Camera, Camera) {
    let c = CAMERA_CENTRE;
    let forward = (CAMERA_TARGET - c).normalize();
    let right = forward.cross(DVec3::Y).normalize();
    let down = forward.cross(right);
    // rows of R are the camera axes in world coordinates
    let r = DMat3::from_cols(right, down, forward).transpose();
    let (axis, angle) = DQuat::from_mat3(&r).to_axis_angle();
    // the same rotation with an angle in [−π, π]
    let angle = if angle > PI { angle - 2.0 * PI } else { angle };
    let rt = axis * angle;
    let t = -(r * c);
    let depth = Camera {
        rt,
        t,
        ..opts.depth_camera.clone()
    };
    let color = Camera {
        rt,
        t: t + offset,
        ..opts.color_camera.clone()
    };
    (depth, color)
}

/// Triangles with per-vertex albedo: the floor (`y = 0`) and back wall as grids of grey vertices with random per-vertex albedo.
struct Room {
    verts: Vec<DVec3>,
    faces: Vec<[u32; 3]>,
    albedo: Vec<[f64; 3]>,
}

impl Room {
    fn new(rng: &mut StdRng) -> Self {
        let mut room = Room {
            verts: Vec::new(),
            faces: Vec::new(),
            albedo: Vec::new(),
        };
        let floor_depth = FLOOR_Z[1] - FLOOR_Z[0];
        room.grid(
            DVec3::new(-ROOM_X, 0.0, FLOOR_Z[1]),
            DVec3::new(2.0 * ROOM_X, 0.0, 0.0),
            DVec3::new(0.0, 0.0, -floor_depth),
            (24, 14),
            (0.35, 0.6),
            rng,
        );
        room.grid(
            DVec3::new(-ROOM_X, 0.0, FLOOR_Z[0]),
            DVec3::new(2.0 * ROOM_X, 0.0, 0.0),
            DVec3::new(0.0, WALL_HEIGHT, 0.0),
            (24, 12),
            (0.6, 0.8),
            rng,
        );
        room
    }

    /// Appends an `n.0 × n.1`-cell grid over the parallelogram `origin + a·u + b·v`, a, b ∈ [0, 1],
    /// facing `u × v`, with grey albedo drawn from `grey`.
    fn grid(
        &mut self,
        origin: DVec3,
        u: DVec3,
        v: DVec3,
        n: (usize, usize),
        grey: (f64, f64),
        rng: &mut StdRng,
    ) {
        let base = self.verts.len() as u32;
        for j in 0..=n.1 {
            for i in 0..=n.0 {
                let (a, b) = (i as f64 / n.0 as f64, j as f64 / n.1 as f64);
                self.verts.push(origin + a * u + b * v);
                self.albedo.push([rng.gen_range(grey.0..grey.1); 3]);
            }
        }
        let id = |i: usize, j: usize| base + (j * (n.0 + 1) + i) as u32;
        for j in 0..n.1 {
            for i in 0..n.0 {
                self.faces.push([id(i, j), id(i + 1, j), id(i, j + 1)]);
                self.faces
                    .push([id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)]);
            }
        }
    }

    /// The scene with a body in it: body vertices first, then the room's.
    fn with_body(&self, body: &[DVec3], faces: &[[u32; 3]], albedo: &[[f64; 3]]) -> Room {
        let n = body.len() as u32;
        Room {
            verts: [body, &self.verts].concat(),
            faces: faces
                .iter()
                .copied()
                .chain(self.faces.iter().map(|f| f.map(|i| i + n)))
                .collect(),
            albedo: [albedo, &self.albedo].concat(),
        }
    }
}

/// File names inside a capture folder.
pub const CAMERA_FILE: &str = "CAM.json";
/// Ground truth as JSON (human-readable, with the measurements).
pub const TRUTH_JSON: &str = "truth.json";
/// Ground truth in `FIT.npz` layout (`betas`, `poses`, `trans`, `albedo`, `sh`, `color_offset`).
pub const TRUTH_NPZ: &str = "truth.npz";
/// Background depth shot (16-bit mm).
pub const BACKGROUND_DEPTH: &str = "background_depth.png";
/// Background colour shot.
pub const BACKGROUND_COLOR: &str = "background_color.png";

/// Colour PNG of view `k`.
pub fn color_file(k: usize) -> String {
    format!("color_{k}.png")
}

/// 16-bit depth PNG (mm) of view `k`.
pub fn depth_file(k: usize) -> String {
    format!("depth_{k}.png")
}

impl Subject {
    /// The true colour camera (`t = depth t + truth.color_offset`).
    pub fn color_camera(&self) -> Camera {
        self.capture.cameras.color_at(self.truth.color_offset)
    }

    /// The truth as JSON (measurements in cm; vectors as arrays, glam being built without serde).
    pub fn truth_json(&self) -> serde_json::Value {
        let t = &self.truth;
        json!({
            "betas": t.betas,
            "poses": t.poses,
            "trans": t.trans.iter().map(|v| v.to_array()).collect::<Vec<_>>(),
            "sh": t.sh,
            "color_offset": t.color_offset.to_array(),
            "floor": t.floor,
            "measurements": t.measurements,
            "views": self.capture.num_views(),
        })
    }

    /// Writes the capture into `dir` (created if missing): `color_K.png` (8-bit RGB),
    /// `depth_K.png` (16-bit mm), the background shots, `CAM.json`, `truth.json` and `truth.npz`.
    pub fn write(&self, dir: &Path) -> Result<(), RgbdError> {
        let io = |what: &Path, e: &dyn std::fmt::Display| {
            RgbdError::invalid("output", format!("{}: {e}", what.display()))
        };
        std::fs::create_dir_all(dir).map_err(|e| io(dir, &e))?;
        let write = |name: &str, bytes: &[u8]| {
            let path = dir.join(name);
            bodykit_io::atomic::write_bytes(&path, bytes).map_err(|e| io(&path, &e))
        };
        let c = &self.capture;
        for (k, (color, depth)) in c.color.iter().zip(&c.depth).enumerate() {
            write(&color_file(k), &color.encode_png()?)?;
            write(&depth_file(k), &depth.encode_depth_png_mm()?)?;
        }
        write(BACKGROUND_DEPTH, &c.background.encode_depth_png_mm()?)?;
        write(BACKGROUND_COLOR, &self.background_color.encode_png()?)?;
        let write_text = |name: &str, text: String| write(name, (text + "\n").as_bytes());
        write_text(CAMERA_FILE, CameraFile::Rgbd(c.cameras.clone()).to_json())?;
        let truth = serde_json::to_string_pretty(&self.truth_json())
            .map_err(|e| RgbdError::invalid("truth", e.to_string()))?;
        write_text(TRUTH_JSON, truth)?;
        let t = &self.truth;
        let f32s = |v: &mut dyn Iterator<Item = f64>| v.map(|x| x as f32).collect::<Vec<f32>>();
        let views = t.poses.len() as u64;
        let pose_dim = t.poses.first().map_or(0, Vec::len) as u64;
        let betas = f32s(&mut t.betas.iter().copied());
        let poses = f32s(&mut t.poses.iter().flatten().copied());
        let trans = f32s(&mut flat(&t.trans).iter().copied());
        let albedo = f32s(&mut t.albedo.iter().flatten().copied());
        let sh = f32s(&mut t.sh.iter().copied());
        let offset = f32s(&mut t.color_offset.as_ref().iter().copied());
        let path = dir.join(TRUTH_NPZ);
        bodykit_io::npz::write_f32_npz(
            &path,
            &[
                ("betas", &[betas.len() as u64], &betas),
                ("poses", &[views, pose_dim], &poses),
                ("trans", &[views, 3], &trans),
                ("albedo", &[t.albedo.len() as u64, 3], &albedo),
                ("sh", &[9], &sh),
                ("color_offset", &[3], &offset),
            ],
        )
        .map_err(|e| io(&path, &e))
    }
}
