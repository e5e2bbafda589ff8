//! The RGB-D fit on synthetic benchmark captures (rgbd::synth).

use bodykit_dr::rgbd::fit::shape_v2v;
use bodykit_dr::rgbd::synth::{self, SynthOptions};
use bodykit_dr::rgbd::{fit, Capture, FitOptions};
use bodykit_dr::CpuRasterizer;
use bodykit_smpl::Model;

#[test]
fn fits_synthetic_capture() {
    let model = Model::load("default").unwrap();
    let seed = std::env::var("SEED").map(|v| v.parse().unwrap()).unwrap_or(1);
    let s = synth::synthesize(
        &model,
        Box::new(CpuRasterizer::default()),
        &SynthOptions {
            seed,
            ..SynthOptions::default()
        },
    )
    .unwrap();
    let cap = Capture::from_synth(&s).unwrap();
    let t = std::time::Instant::now();
    let t0 = std::time::Instant::now();
    let opts = FitOptions {
        progress: Some(std::sync::Arc::new(move |s: &str, i: usize, _| {
            eprintln!("{:7.2}s {s} {i}", t0.elapsed().as_secs_f64());
            true
        })),
        ..FitOptions::default()
    };
    let r = fit(&model, &cap, &opts).unwrap();
    for s in &r.stages {
        eprintln!(
            "{:30} {:6.2}s it {:3} cost {:.3e} -> {:.3e} {:?}",
            s.name, s.seconds, s.solve.iterations, s.solve.initial_cost, s.solve.final_cost, s.solve.termination
        );
    }
    let v2v = shape_v2v(&model, &r.betas, &s.truth.betas).unwrap();
    let v2v0 = shape_v2v(&model, &[], &s.truth.betas).unwrap();
    eprintln!("total {:.2}s v2v {:.1} mm (mean shape {:.1} mm)", t.elapsed().as_secs_f64(), v2v * 1e3, v2v0 * 1e3);
    eprintln!("betas {:?}\ntruth {:?}", &r.betas, &s.truth.betas[..10]);
    eprintln!("trans {:?} truth {:?}", r.trans, s.truth.trans);
    eprintln!("offset {:?} truth {:?} guess {:?}", r.color_offset, s.truth.color_offset, s.color_offset_guess);
    eprintln!("sh {:?}\ntruth {:?}", r.appearance.sh, s.truth.sh);
    eprintln!("root {:?} {:?} truth {:?} {:?}", &r.poses[0][..3], &r.poses[1][..3], &s.truth.poses[0][..3], &s.truth.poses[1][..3]);
}
