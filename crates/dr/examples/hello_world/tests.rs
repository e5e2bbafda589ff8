//! The Fig 4-2/4-3 hello world at reduced size: from a start ≥ 20 % off, the two-stage
//! Gaussian-pyramid fit recovers the hidden translation and rotation and explains the image.

use crate::fit::{EarthPose, HelloWorld};
use bodykit_dr::CpuRasterizer;

fn dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt()
}

#[test]
fn earth_fit_converges_from_an_offset_start() {
    let (truth, start) = (EarthPose::TRUTH, EarthPose::START);
    // ≥ 20 % off: sideways relative to the unit radius, in depth relative to the distance.
    assert!(dist(&start.translation[..2], &truth.translation[..2]) >= 0.2);
    assert!(
        (start.translation[2] - truth.translation[2]).abs() >= 0.2 * truth.translation[2] - 1e-12
    );

    let cfg = HelloWorld {
        width: 96,
        height: 72,
        rings: 16,
        segments: 24,
        texture_width: 128,
        levels: 5,
        max_iter: 40,
        ..Default::default()
    };
    let o = cfg.run(Box::new(CpuRasterizer::default())).unwrap();
    let f = o.fitted;
    let (dt, dr) = (
        dist(&f.translation, &truth.translation),
        dist(&f.rotation, &truth.rotation),
    );
    let mean = |d: &[f64]| d.iter().sum::<f64>() / d.len() as f64;
    let (d0, d1) = (
        mean(&o.panels.initial_difference.data),
        mean(&o.panels.final_difference.data),
    );
    println!(
        "energy {:.3e} -> {:.3e} (stage 1) -> {:.3e}; |dt| {dt:.4}, |dr| {dr:.4}; \
         mean |difference| {d0:.4} -> {d1:.4}",
        o.stage1.initial_cost, o.stage1.final_cost, o.stage2.final_cost
    );
    assert!(o.stage1.final_cost < 0.8 * o.stage1.initial_cost);
    assert!(o.stage2.final_cost < 0.02 * o.stage1.initial_cost);
    assert!(dt < 0.04, "translation off by {dt}: {:?}", f.translation);
    assert!(dr < 0.03, "rotation off by {dr}: {:?}", f.rotation);
    // The 9 SH coefficients are poorly conditioned on one hemisphere of normals: checked
    // through the image, not one by one.
    assert!(d1 < 0.1 * d0, "mean |difference| {d0} -> {d1}");
}
