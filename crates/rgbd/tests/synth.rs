//! The synthetic RGB-D benchmark capture: geometry of the rendered depth, the noise model's
//! statistics, and the files written for `bodykit fit rgbd`.

use bodykit_dr::camera::project_point;
use bodykit_dr::camera::RgbdCameras;
use bodykit_dr::{Camera, CpuRasterizer, Image};
use bodykit_rgbd::synth::{self, DepthNoise, SynthOptions};
use bodykit_smpl::BodyParams;
use bodykit_smpl::Model;
use glam::DVec3;
use rand::rngs::StdRng;
use rand::SeedableRng;

fn capture(noise: DepthNoise, seed: u64) -> synth::Subject {
    let model = Model::load("default").unwrap();
    let opts = SynthOptions {
        seed,
        noise,
        ..SynthOptions::default()
    };
    synth::synthesize(&model, Box::new(CpuRasterizer::default()), &opts).unwrap()
}

/// World point seen at pixel (u, v) with camera depth z.
fn back_project(cam: &Camera, u: f64, v: f64, z: f64) -> DVec3 {
    cam.unproject(u, v, z)
}

/// Without noise every background pixel lies on the floor (y = 0) or the wall (z = −1.5) to
/// within f32 rasterisation error, and both are seen.
#[test]
fn background_depth_matches_the_floor_and_wall_planes() {
    let cap = capture(DepthNoise::none(), 1);
    let (d, cam) = (&cap.capture.background, &cap.capture.cameras.depth);
    let (mut floor, mut wall) = (0, 0);
    for y in 0..d.height {
        for x in 0..d.width {
            let z = d.data[y * d.width + x];
            assert!(z > 0.5, "pixel ({x}, {y}) has no depth");
            let p = back_project(cam, x as f64, y as f64, z);
            let (df, dw) = (p.y.abs(), (p.z + 1.5).abs());
            assert!(df.min(dw) < 2e-4, "({x}, {y}) -> {p}: off both planes");
            if df < dw {
                floor += 1;
            } else {
                wall += 1;
            }
        }
    }
    let n = d.width * d.height;
    assert!(
        floor > n / 10 && wall > n / 3,
        "floor {floor} wall {wall} of {n}"
    );
}

/// The person covers a plausible part of each depth view, only in front of the background, and
/// the pelvis of the truth projects onto body pixels.
#[test]
fn the_body_stands_in_front_of_the_background() {
    let cap = capture(DepthNoise::none(), 2);
    let model = Model::load("default").unwrap();
    for (k, d) in cap.capture.depth.iter().enumerate() {
        let bg = &cap.capture.background;
        let closer = d
            .data
            .iter()
            .zip(&bg.data)
            .filter(|(a, b)| **a < **b - 0.05)
            .count();
        let farther = d
            .data
            .iter()
            .zip(&bg.data)
            .filter(|(a, b)| **a > **b + 1e-3)
            .count();
        assert_eq!(farther, 0, "view {k}: body pixels behind the background");
        assert!(
            (8000..80000).contains(&closer),
            "view {k}: {closer} body pixels"
        );
        let t = &cap.truth;
        let out = model
            .forward(
                &BodyParams::new(t.betas.to_vec(), t.poses[k].to_vec(), t.trans[k]),
                bodykit_smpl::Skinning::Lbs,
            )
            .unwrap();
        let min_y = out
            .vertices
            .iter()
            .map(|v| v[1])
            .fold(f64::INFINITY, f64::min);
        assert!(min_y.abs() < 1e-9, "view {k}: feet at y = {min_y}");
        let [u, v, z] = project_point(
            &cap.capture.cameras.depth.params(),
            out.joints[0].to_array(),
        );
        let p = d.index(u.round() as usize, v.round() as usize, 0);
        assert!(
            d.data[p] < z && d.data[p] > z - 0.2,
            "view {k}: depth {} at the pelvis (z = {z})",
            d.data[p]
        );
    }
    for a in 0..3 {
        let off = cap.color_camera().t[a] - cap.capture.cameras.depth.t[a];
        assert!((off - cap.truth.color_offset[a]).abs() < 1e-12);
    }
}

/// Distance from `p` to the triangle `abc` (Ericson, Real-Time Collision Detection 5.1.5).
fn point_triangle(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> f64 {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return p.distance(a);
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return p.distance(b);
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return p.distance(a + ab * (d1 / (d1 - d3)));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return p.distance(c);
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return p.distance(a + ac * (d2 / (d2 - d6)));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0 {
        return p.distance(b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6))));
    }
    let denom = 1.0 / (va + vb + vc);
    p.distance(a + ab * (vb * denom) + ac * (vc * denom))
}

/// Without noise, body pixels of the depth views back-project onto the true posed mesh, so
/// `rt`/`t`, the intrinsics and the truth's poses and translations agree.
#[test]
fn body_depth_lies_on_the_true_mesh() {
    let cap = capture(DepthNoise::none(), 4);
    let model = Model::load("default").unwrap();
    for (k, d) in cap.capture.depth.iter().enumerate() {
        let t = &cap.truth;
        let verts: Vec<DVec3> = model
            .forward(
                &BodyParams::new(t.betas.to_vec(), t.poses[k].to_vec(), t.trans[k]),
                bodykit_smpl::Skinning::Lbs,
            )
            .unwrap()
            .vertices;
        let mut dist: Vec<f64> = (0..d.data.len())
            .step_by(31)
            .filter(|&p| d.data[p] < cap.capture.background.data[p] - 0.05)
            .map(|p| {
                let q = back_project(
                    &cap.capture.cameras.depth,
                    (p % d.width) as f64,
                    (p / d.width) as f64,
                    d.data[p],
                );
                model
                    .faces
                    .iter()
                    .map(|f| {
                        let [a, b, c] = f.map(|i| verts[i as usize]);
                        point_triangle(q, a, b, c)
                    })
                    .fold(f64::INFINITY, f64::min)
            })
            .collect();
        dist.sort_by(f64::total_cmp);
        let (median, max) = (dist[dist.len() / 2], dist[dist.len() - 1]);
        assert!(dist.len() > 400, "{} samples", dist.len());
        assert!(
            median < 1e-4 && max < 2e-3,
            "view {k}: median {median} max {max}"
        );
    }
}

/// On a flat image at 2 m and 3 m: σ = 1.5 mm · z², values on the mm grid, the dropout rate.
#[test]
fn depth_noise_has_the_kinect_statistics() {
    let noise = DepthNoise::default();
    let mut rng = StdRng::seed_from_u64(7);
    for z in [2.0, 3.0] {
        let flat = Image::filled(200, 200, 1, z);
        let out = noise.apply(&flat, &mut rng).unwrap();
        let valid: Vec<f64> = out.data.iter().copied().filter(|&d| d > 0.0).collect();
        let missing = 1.0 - valid.len() as f64 / out.data.len() as f64;
        // binomial σ of the rate at n = 40000: 5e-4
        assert!(
            (missing - noise.dropout).abs() < 2.5e-3,
            "missing {missing}"
        );
        assert!(valid
            .iter()
            .all(|d| ((d * 1000.0).round() - d * 1000.0).abs() < 1e-6));
        let mean = valid.iter().sum::<f64>() / valid.len() as f64;
        let var = valid.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / valid.len() as f64;
        // quantisation adds q²/12
        let expect = (noise.sigma(z).powi(2) + 1e-6 / 12.0).sqrt();
        assert!((mean - z).abs() < 4.0 * expect / (valid.len() as f64).sqrt());
        assert!(
            (var.sqrt() / expect - 1.0).abs() < 0.03,
            "σ {} vs {expect}",
            var.sqrt()
        );
    }
    // a depth step drops about half of the pixels on either side of it
    let mut step = Image::filled(100, 100, 1, 2.0);
    for y in 0..100 {
        for x in 50..100 {
            step.data[y * 100 + x] = 2.5;
        }
    }
    let out = noise.apply(&step, &mut rng).unwrap();
    let edge_missing = (0..100)
        .flat_map(|y| [49, 50].map(|x| out.data[y * 100 + x]))
        .filter(|&d| d == 0.0)
        .count();
    assert!((70..130).contains(&edge_missing), "{edge_missing} of 200");
}

/// Written files read back as the in-memory capture: 8-bit RGB colour, 16-bit mm depth, the
/// cameras in `CAM.json` (read by the fit's reader), the truth in `truth.json` / `truth.npz`.
#[test]
fn capture_files_round_trip() {
    let cap = capture(DepthNoise::default(), 3);
    let dir = tempfile::tempdir().unwrap();
    cap.write(dir.path()).unwrap();
    for k in 0..2 {
        let c = image::open(dir.path().join(synth::color_file(k))).unwrap();
        let c = c.as_rgb8().expect("8-bit RGB");
        assert_eq!(c.dimensions(), (640, 480));
        let want = &cap.capture.color[k];
        let diff = c
            .as_raw()
            .iter()
            .zip(&want.data)
            .map(|(&a, &b)| (a as f64 / 255.0 - b).abs())
            .fold(0.0, f64::max);
        assert!(diff <= 0.5 / 255.0 + 1e-9, "colour {k} differs by {diff}");
        let d = image::open(dir.path().join(synth::depth_file(k))).unwrap();
        let d = d.as_luma16().expect("16-bit depth");
        assert_eq!(d.dimensions(), (640, 480));
        let mm: Vec<f64> = cap.capture.depth[k]
            .data
            .iter()
            .map(|z| (z * 1000.0).round())
            .collect();
        assert!(d.as_raw().iter().zip(&mm).all(|(&a, &b)| a as f64 == b));
    }
    let b = image::open(dir.path().join(synth::BACKGROUND_DEPTH)).unwrap();
    assert!(b.as_luma16().is_some());
    let cams = RgbdCameras::load(&dir.path().join(synth::CAMERA_FILE)).unwrap();
    assert_eq!(cams, cap.capture.cameras);
    assert_eq!(cams.depth, cap.capture.cameras.depth);
    assert_eq!(cams.color_at(cap.truth.color_offset), cap.color_camera());
    let f = |v: &serde_json::Value| v.as_f64().unwrap();
    let arr = |v: &serde_json::Value| -> Vec<f64> { v.as_array().unwrap().iter().map(f).collect() };
    let truth: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join(synth::TRUTH_JSON)).unwrap())
            .unwrap();
    assert_eq!(arr(&truth["betas"]), *cap.truth.betas);
    assert_eq!(f(&truth["measurements"]["hip"]), cap.truth.measurements.hip);
    let npz = bodykit_smpl::Params::load(&dir.path().join(synth::TRUTH_NPZ)).unwrap();
    assert_eq!(npz.num_bodies(), 2);
    let close = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-6);
    assert!(close(&npz.betas[..npz.num_betas], &cap.truth.betas));
    assert!(close(&npz.poses[72..144], &cap.truth.poses[1]));
}
