//! Where stage I's energy has its minimum on the synthetic benchmark: the final-stage problem
//! (Sec 3.6 weights, the 12 frames stage I draws) solved from the true shape, markers, poses and
//! translations, for subjects 1–5 of `bodykit mosh-synthetic --markerset cmu41`. Its shape
//! error bounds what any optimiser of that energy can reach; the pipeline's own error is next
//! to it in `crates/mosh/BENCHMARKS.md`.
//!
//! `cargo run --release -p bodykit-mosh --example stage1_from_truth [-- FRAMES INIT SHAPE]`:
//! FRAMES stage-I frames (12), INIT and SHAPE scale λ_I and λ_β (1).

use bodykit_autodiff::solve::{dogleg, DoglegOptions};
use bodykit_mosh::body::Body;
use bodykit_mosh::energy::{nearest_faces, Placement, ShapeProblem, Weights};
use bodykit_mosh::markerset_default;
use bodykit_mosh::prior::PosePrior;
use bodykit_mosh::stage1::{choose_frames, Stage1Options};
use bodykit_mosh::synth::{self, SynthOptions};
use bodykit_smpl::Model;
use glam::DVec3;

/// The benchmark's held-out markers (`bodykit mosh-synthetic`'s default).
const HOLDOUT: [&str; 5] = ["LUPA", "RTHI", "T10", "LSHN", "RFRM"];

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<f64> = std::env::args()
        .skip(1)
        .map(|a| a.parse())
        .collect::<Result<_, _>>()?;
    let arg = |i: usize, default: f64| args.get(i).copied().unwrap_or(default);
    let (num_frames, init, shape) = (arg(0, 12.0) as usize, arg(1, 1.0), arg(2, 1.0));
    let model = Model::load("default")?;
    let layout = markerset_default::place_named(&model, "cmu41").expect("a built-in set")?;
    let (labels, placements) = Placement::from_layout(&layout);
    let prior = PosePrior::for_joints(model.num_joints());
    let body = Body::new(&model);
    let s1 = Stage1Options::default();
    let mut weights = Weights::STAGE1;
    weights.init *= init;
    weights.shape *= shape;
    let mut total = 0.0;
    for seed in 1..=5 {
        let opts = SynthOptions {
            num_frames: 720,
            fps: 120.0,
            seed,
            ..SynthOptions::default()
        };
        let truth = synth::generate(&model, &labels, &placements, &prior, &opts)?;
        let fit = truth.data.select(|l| !HOLDOUT.contains(&l));
        let latent: Vec<DVec3> = fit
            .labels
            .iter()
            .map(|l| truth.latent[labels.iter().position(|m| m == l).expect("a label")])
            .collect();
        let frames = choose_frames(&fit.frames, num_frames, s1.min_markers, s1.seed);
        let selected: Vec<_> = frames.iter().map(|&t| fit.frames[t].clone()).collect();
        let nb = truth.betas.len();
        let mut x = truth.betas.clone();
        x.extend(latent.iter().flat_map(|p| p.to_array()));
        for &t in &frames {
            x.extend(&truth.poses[t]);
            x.extend(truth.trans[t].to_array());
        }
        let marker_weights = vec![1.0; latent.len()];
        // three solves, the markers' triangles re-estimated between them as stage I does
        for _ in 0..3 {
            let markers: Vec<DVec3> = (0..latent.len())
                .map(|i| DVec3::from_slice(&x[nb + 3 * i..nb + 3 * i + 3]))
                .collect();
            let faces = nearest_faces(&body, &x[..nb], &markers);
            let problem = ShapeProblem::new(
                &body,
                &fit.placements,
                &selected,
                &marker_weights,
                &prior,
                weights,
                faces,
            );
            let dopts = DoglegOptions {
                max_iter: 50,
                ..DoglegOptions::default()
            };
            x = dogleg(&problem, &x, &dopts)?.x;
        }
        let v2v = 1e3 * synth::shape_v2v(&model, &x[..nb], &truth.betas);
        println!("subject {seed}: shape v2v {v2v:.2} mm from the truth");
        total += v2v;
    }
    println!(
        "mean {:.2} mm ({num_frames} frames, λ_I ×{init}, λ_β ×{shape})",
        total / 5.0
    );
    Ok(())
}
