//! The RGB-D body fit (thesis Sec 4.6.1) on synthetic captures of benchmark body 1: a short fit
//! (one rigid stage, 160×120 images) for quick comparisons, and the full default fit on the
//! default two-view 640×480 capture, the quantity of the ≤ 20 s goal (about 15 s per sample on
//! 2 cores, so it runs 10 samples).
//!
//! `cargo bench -p bodykit-benches --bench rgbd_fit -- short` runs the quick one only.

use std::time::Duration;

use bodykit_dr::{Camera, CpuRasterizer};
use bodykit_rgbd::synth::{self, SynthOptions};
use bodykit_rgbd::{fit, Capture, FitOptions};
use bodykit_smpl::Model;
use criterion::{criterion_group, criterion_main, Criterion};

fn capture(model: &Model, opts: SynthOptions) -> Capture {
    let s = synth::synthesize(model, Box::new(CpuRasterizer::default()), &opts)
        .expect("synthetic capture");
    s.capture
}

fn bench(c: &mut Criterion) {
    let model = Model::load("default").expect("built-in model");
    let mut group = c.benchmark_group("rgbd_fit");
    group.sample_size(10);

    let cam = |f: f64| Camera {
        dist: [-0.02, 0.01, 0.0, 0.0, 0.0],
        ..Camera::pinhole(f, 160, 120)
    };
    let small = capture(
        &model,
        SynthOptions {
            seed: 1,
            depth_camera: cam(143.0),
            color_camera: cam(131.0),
            ..SynthOptions::default()
        },
    );
    let short = FitOptions::quick();
    group.bench_function("short, 160x120, one rigid stage", |b| {
        b.iter(|| fit(&model, &small, &short).expect("fit"))
    });

    let full = capture(
        &model,
        SynthOptions {
            seed: 1,
            ..SynthOptions::default()
        },
    );
    group.measurement_time(Duration::from_secs(300));
    group.bench_function("default fit, 640x480, two views", |b| {
        b.iter(|| fit(&model, &full, &FitOptions::default()).expect("fit"))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
