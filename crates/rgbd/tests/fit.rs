//! The RGB-D fit on synthetic captures of known bodies (rgbd::synth): the appearance solve's
//! Jacobian and its recovery of light and colours, the geometry energy's minimum at the truth,
//! bad-input errors naming the file or field, and a short end-to-end fit writing FIT.npz.
//! `benchmark_fit` (ignored) runs the full default fit on the default benchmark capture.

use bodykit_autodiff::{compare, Array, ArrayProblem, LeastSquares};
use bodykit_dr::{Camera, CpuRasterizer};
use bodykit_rgbd::appearance::{solve_appearance, AppearanceProblem, AppearanceWeights};
use bodykit_rgbd::energy::{Appearances, GeometryEnergy, Unknowns};
use bodykit_rgbd::fit::{fit_from, footpad_vertices, initial_estimate, Estimate, GeometryStage};
use bodykit_rgbd::points::floor_plane;
use bodykit_rgbd::synth::{self, DepthNoise, SynthOptions};
use bodykit_rgbd::{fit, Capture, FitOptions};
use bodykit_smpl::metrics::shape_v2v;
use bodykit_smpl::{Betas, BodyParams, Model, Skinning};

/// A 160×120 capture (both cameras) of benchmark body `seed`.
fn small(seed: u64, noise: DepthNoise, color_noise: f64) -> synth::Subject {
    let model = Model::load("default").unwrap();
    let cam = |f: f64| Camera {
        dist: [-0.02, 0.01, 0.0, 0.0, 0.0],
        ..Camera::pinhole(f, 160, 120)
    };
    let opts = SynthOptions {
        seed,
        noise,
        color_noise,
        depth_camera: cam(143.0),
        color_camera: cam(131.0),
        ..SynthOptions::default()
    };
    synth::synthesize(&model, Box::new(CpuRasterizer::default()), &opts).unwrap()
}

fn truth_vertices(model: &Model, s: &synth::Subject) -> Vec<Vec<glam::DVec3>> {
    let t = &s.truth;
    (0..t.poses.len())
        .map(|i| {
            model
                .forward(
                    &BodyParams::new(t.betas.to_vec(), t.poses[i].to_vec(), t.trans[i]),
                    Skinning::Lbs,
                )
                .unwrap()
                .vertices
        })
        .collect()
}

fn appearance_problem(model: &Model, s: &synth::Subject) -> AppearanceProblem {
    let verts = truth_vertices(model, s);
    let cams = vec![s.color_camera(); verts.len()];
    AppearanceProblem::new(
        &model.faces,
        &verts,
        &cams,
        &s.capture.color,
        s.truth.sh[0],
        AppearanceWeights::default(),
    )
    .unwrap()
}

#[test]
fn appearance_jacobian_matches_finite_differences() {
    let model = Model::load("default").unwrap();
    let s = small(3, DepthNoise::none(), 0.0);
    let p = appearance_problem(&model, &s);
    let x = p.params_of(&Appearances {
        albedo: s.truth.albedo.clone(),
        sh: s.truth.sh,
    });
    let (_, j) = p.evaluate(&x, true).unwrap();
    let jt = j.unwrap().transpose();
    // columns: the first albedo channels that some pixel sees, and every free SH coefficient
    let mut cols: Vec<usize> = (0..3 * model.num_vertices())
        .filter(|&c| jt.row(c).count() > 3)
        .step_by(997)
        .take(6)
        .collect();
    cols.extend(3 * model.num_vertices()..p.num_params());
    assert!(cols.len() == 14, "{cols:?}");
    let h = 1e-6;
    for &c in &cols {
        let (mut a, mut b) = (x.clone(), x.clone());
        a[c] += h;
        b[c] -= h;
        let (ra, rb) = (
            p.evaluate(&a, false).unwrap().0,
            p.evaluate(&b, false).unwrap().0,
        );
        let fd: Vec<f64> = ra
            .iter()
            .zip(&rb)
            .map(|(u, v)| (u - v) / (2.0 * h))
            .collect();
        let mut analytic = vec![0.0; fd.len()];
        for (r, v) in jt.row(c) {
            analytic[r] = v;
        }
        let d = compare(&analytic, &fd);
        assert!(d.max_rel < 1e-5, "column {c}: {d:?}");
    }
}

#[test]
fn appearance_recovers_light_and_colours_at_known_geometry() {
    let model = Model::load("default").unwrap();
    let s = small(4, DepthNoise::none(), 0.0);
    let p = appearance_problem(&model, &s);
    let mut flat = [0.0; 9];
    flat[0] = s.truth.sh[0];
    let start = Appearances {
        albedo: vec![[0.5; 3]; model.num_vertices()],
        sh: flat,
    };
    let cost0 = bodykit_autodiff::cost(&p.evaluate(&p.params_of(&start), false).unwrap().0);
    let (fitted, report) = solve_appearance(&p, &start, 10).unwrap();
    // colour residuals in σ = 0.05 units: RMS well below one σ over every observed pixel
    let r = p.evaluate(&p.params_of(&fitted), false).unwrap().0;
    let color = &r[..3 * p.num_samples()];
    let rms = (color.iter().map(|v| v * v).sum::<f64>() / color.len() as f64).sqrt() * 0.05;
    eprintln!(
        "cost {cost0:.3e} -> {:.3e}, colour RMS {rms:.4}; sh {:?} truth {:?}",
        report.final_cost, fitted.sh, s.truth.sh
    );
    assert!(rms < 0.03, "colour RMS {rms}");
    // the light's direction (band 1 at the true band 0) within about 25°: albedo and light
    // trade off where the smoothness prior is weak
    let band1 = |sh: &[f64; 9]| glam::DVec3::new(sh[3], sh[1], sh[2]);
    let (a, b) = (band1(&fitted.sh), band1(&s.truth.sh));
    let cos = a.dot(b) / (a.length() * b.length());
    assert!(cos > 0.9, "light direction cosine {cos}");
}

#[test]
fn geometry_energy_is_lowest_at_the_truth() {
    let model = Model::load("default").unwrap();
    let s = small(5, DepthNoise::default(), 0.01);
    let cap = s.capture.clone();
    let floor = floor_plane(&cap.cameras.depth, &cap.background).unwrap();
    assert!(
        (floor.normal[1] - 1.0).abs() < 0.01 && floor.offset.abs() < 0.01,
        "{floor:?}"
    );
    let t = &s.truth;
    let mut e = GeometryEnergy::new(
        &model,
        10,
        cap,
        floor,
        footpad_vertices(&model),
        Appearances {
            albedo: t.albedo.clone(),
            sh: t.sh,
        },
    )
    .unwrap();
    e.use_color = true;
    let mut x = t.betas[..10].to_vec();
    for (p, tr) in t.poses.iter().zip(&t.trans) {
        x.extend(p);
        x.extend_from_slice(tr.as_ref());
    }
    x.extend_from_slice(t.color_offset.as_ref());
    let p = ArrayProblem::new(e.shapes(), |v: &[Array]| e.residuals(v), &x).unwrap();
    let cost = |x: &[f64]| bodykit_autodiff::cost(&p.evaluate(x, false).unwrap().0);
    let at_truth = cost(&x);
    let k3 = 3 * model.num_joints();
    // translation of view 0 by 3 cm along each axis, its turn by 0.1 rad, β₀ by 1, offset x 2 cm
    let tr0 = 10 + k3;
    for (index, delta) in [
        (tr0, 0.03),
        (tr0, -0.03),
        (tr0 + 1, 0.03),
        (tr0 + 1, -0.03),
        (tr0 + 2, 0.03),
        (tr0 + 2, -0.03),
        (11, 0.1),
        (11, -0.1),
        (0, 1.0),
        (0, -1.0),
        (x.len() - 3, 0.02),
        (x.len() - 3, -0.02),
    ] {
        let mut y = x.clone();
        y[index] += delta;
        let c = cost(&y);
        assert!(
            c > at_truth,
            "x[{index}] + {delta}: {c:.4e} <= {at_truth:.4e}"
        );
    }
}

#[test]
fn bad_input_names_the_file_or_field() {
    let s = small(6, DepthNoise::default(), 0.01);
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    s.write(d).unwrap();
    let p = |name: &str| d.join(name);
    let (c0, c1) = (p(&synth::color_file(0)), p(&synth::color_file(1)));
    let (d0, d1) = (p(&synth::depth_file(0)), p(&synth::depth_file(1)));
    let (bg, cam) = (p(synth::BACKGROUND_DEPTH), p(synth::CAMERA_FILE));
    let load = |c: &[&std::path::Path], dd: &[&std::path::Path], b: &std::path::Path, k| {
        Capture::load(c, dd, b, k)
            .map(|_| ())
            .unwrap_err()
            .to_string()
    };
    Capture::load(&[&c0, &c1], &[&d0, &d1], &bg, &cam).unwrap();
    // different numbers of colour and depth views
    let e = load(&[&c0], &[&d0, &d1], &bg, &cam);
    assert!(e.contains("1 colour and 2 depth"), "{e}");
    // depth in the wrong bit depth: an 8-bit PNG
    let eight = p("depth_8bit.png");
    std::fs::write(&eight, s.capture.depth[0].encode_png().unwrap()).unwrap();
    let e = load(&[&c0, &c1], &[&eight, &d1], &bg, &cam);
    assert!(e.contains("depth_8bit.png") && e.contains("16-bit"), "{e}");
    // mismatched image size
    let wrong = p("color_small.png");
    let small = bodykit_dr::Image::filled(80, 60, 3, 0.5);
    std::fs::write(&wrong, small.encode_png().unwrap()).unwrap();
    let e = load(&[&c0, &wrong], &[&d0, &d1], &bg, &cam);
    assert!(
        e.contains("color_small.png") && e.contains("expected 160x120x3"),
        "{e}"
    );
    // no person in view: the background shot given as a view
    let e = load(&[&c0, &c1], &[&d0, &bg], &bg, &cam);
    assert!(
        e.contains("depth_1.png") || e.contains("background_depth.png"),
        "{e}"
    );
    assert!(e.contains("no person in view"), "{e}");
    // missing camera field
    let mut json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&cam).unwrap()).unwrap();
    json["color"].as_object_mut().unwrap().remove("cy");
    let broken = p("CAM_broken.json");
    std::fs::write(&broken, json.to_string()).unwrap();
    let e = load(&[&c0, &c1], &[&d0, &d1], &bg, &broken);
    assert!(
        e.contains("CAM_broken.json") && e.contains("`color.cy`"),
        "{e}"
    );
}

#[test]
fn short_fit_lowers_the_energy_and_writes_fit_npz() {
    let model = Model::load("default").unwrap();
    let s = small(7, DepthNoise::default(), 0.01);
    let cap = s.capture.clone();
    let opts = FitOptions::quick();
    let r = fit(&model, &cap, &opts).unwrap();
    let geometry = &r.stages[1].solve;
    assert!(geometry.final_cost < geometry.initial_cost, "{geometry:?}");
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("FIT.npz");
    r.save_npz(&path).unwrap();
    let f = bodykit_io::npz::read_npz(&path).unwrap();
    let shape = |k: &str| {
        bodykit_io::npz::expect_array(&f, "FIT.npz", k)
            .unwrap()
            .shape
            .clone()
    };
    assert_eq!(shape("betas"), vec![10]);
    assert_eq!(shape("poses"), vec![2, 72]);
    assert_eq!(shape("trans"), vec![2, 3]);
    assert_eq!(shape("albedo"), vec![model.num_vertices(), 3]);
    assert_eq!(shape("sh"), vec![9]);
    assert_eq!(shape("color_offset"), vec![3]);
    let panels = bodykit_rgbd::panels::panels(&model, &cap, &r).unwrap();
    assert_eq!((panels.width, panels.height), (3 * 160, 2 * 120));
}

/// The energy's minimum is the truth: from the truth, on a noise-free capture, a body solve at
/// full resolution keeps the shape within 2 mm (holding every footpad vertex on the floor, as
/// the floor term once did, moves it 16.7 mm).
#[test]
fn body_solve_from_the_truth_keeps_the_shape() {
    let model = Model::load("default").unwrap();
    let s = small(8, DepthNoise::none(), 0.0);
    let cap = s.capture.clone();
    let t = &s.truth;
    let start = Estimate {
        betas: t.betas[..10].into(),
        poses: t.poses.clone(),
        trans: t.trans.clone(),
        offset: t.color_offset,
        appearance: Appearances {
            albedo: t.albedo.clone(),
            sh: t.sh,
        },
    };
    let opts = FitOptions {
        stages: vec![GeometryStage {
            halvings: 0,
            rho: 1.0,
            unknowns: Unknowns::Body,
            max_iter: 6,
            ..FitOptions::quick().stages[0]
        }],
        ..FitOptions::quick()
    };
    let r = fit_from(&model, &cap, start, &opts).unwrap();
    let v2v = shape_v2v(&model, &r.betas, &t.betas);
    eprintln!("shape v2v from the truth: {:.2} mm", v2v * 1e3);
    assert!(v2v < 2e-3, "shape moved {v2v} m from the truth");
}

/// A start a metre from the person (each view shifted by (1, 0.5, −1) m) is brought back: the
/// quick fit lands both views within 5 cm.
#[test]
fn fit_from_a_start_a_metre_away() {
    let model = Model::load("default").unwrap();
    let s = small(9, DepthNoise::default(), 0.01);
    let cap = s.capture.clone();
    let floor = floor_plane(&cap.cameras.depth, &cap.background).unwrap();
    let mut start = initial_estimate(&model, &cap, &floor, 10).unwrap();
    for t in &mut start.trans {
        *t += glam::DVec3::new(1.0, 0.5, -1.0);
    }
    let r = fit_from(&model, &cap, start, &FitOptions::quick()).unwrap();
    for (k, (fitted, truth)) in r.trans.iter().zip(&s.truth.trans).enumerate() {
        let err = fitted.distance(*truth);
        assert!(err < 0.05, "view {k}: translation {fitted:?} vs {truth:?}");
    }
}

/// The benchmark: the default fit on the default capture (depth and colour 640×480) of
/// body `SEED` (default 1); prints stage times, shape v2v and the recovered unknowns.
#[test]
#[ignore]
fn benchmark_fit() {
    let model = Model::load("default").unwrap();
    let seed = std::env::var("SEED").map_or(1, |v| v.parse().unwrap());
    let s = synth::synthesize(
        &model,
        Box::new(CpuRasterizer::default()),
        &SynthOptions {
            seed,
            ..SynthOptions::default()
        },
    )
    .unwrap();
    let cap = s.capture.clone();
    let t = std::time::Instant::now();
    let r = fit(&model, &cap, &FitOptions::default()).unwrap();
    for st in &r.stages {
        eprintln!(
            "{:30} {:7.2} s  {:3} it  cost {:.3e} -> {:.3e} {:?}",
            st.name,
            st.seconds,
            st.solve.iterations,
            st.solve.initial_cost,
            st.solve.final_cost,
            st.solve.termination
        );
    }
    let v2v = shape_v2v(&model, &r.betas, &s.truth.betas);
    let mean = shape_v2v(&model, &Betas::default(), &s.truth.betas);
    eprintln!(
        "fit {:.1} s; shape v2v {:.1} mm (mean shape: {:.1} mm)",
        t.elapsed().as_secs_f64(),
        v2v * 1e3,
        mean * 1e3
    );
    eprintln!("trans {:?}\ntruth {:?}", r.trans, s.truth.trans);
    eprintln!(
        "offset {:?} truth {:?}",
        r.color_offset, s.truth.color_offset
    );
    let roots: Vec<&[f64]> = r.poses.iter().map(|p| &p[..3]).collect();
    let truth: Vec<&[f64]> = s.truth.poses.iter().map(|p| &p[..3]).collect();
    eprintln!("roots {roots:?}\ntruth {truth:?}");
}
