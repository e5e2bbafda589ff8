//! Where stage I's energy has its minimum on the synthetic benchmark: the final-stage problem
//! (Sec 3.6 weights, the 12 frames stage I draws) solved from the true shape, markers, poses and
//! translations, for the first subjects of `bodykit mosh-synthetic --markerset cmu41`. Its shape
//! error bounds what any optimiser of that energy can reach; the pipeline's own error is next
//! to it in `crates/mosh/BENCHMARKS.md`.
//!
//! `cargo run --release -p bodykit-mosh --example stage1_from_truth [-- FRAMES INIT SHAPE POSE
//! PLACEMENT NOISE SUBJECTS]`: FRAMES stage-I frames (12); INIT, SHAPE and POSE scale λ_I, λ_β
//! and λ_θ (1); PLACEMENT and NOISE are the generator's placement error and marker noise in mm
//! (10, 1); SUBJECTS the number of subjects, seeds 1.. (5). `0 0` for PLACEMENT NOISE gives
//! perfect markers, so what is left is the priors' pull.

use bodykit_autodiff::solve::{dogleg, DoglegOptions};
use bodykit_mosh::body::Body;
use bodykit_mosh::energy::{nearest_faces, ShapeProblem, Weights};
use bodykit_mosh::prior::PosePrior;
use bodykit_mosh::stage1::{choose_frames, Stage1Options};
use bodykit_mosh::synth::{self, SynthOptions};
use bodykit_smpl::Model;
use glam::DVec3;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<f64> = std::env::args()
        .skip(1)
        .map(|a| a.parse())
        .collect::<Result<_, _>>()?;
    let arg = |i: usize, default: f64| args.get(i).copied().unwrap_or(default);
    let (num_frames, init, shape, pose) =
        (arg(0, 12.0) as usize, arg(1, 1.0), arg(2, 1.0), arg(3, 1.0));
    let (placement, noise, subjects) =
        (1e-3 * arg(4, 10.0), 1e-3 * arg(5, 1.0), arg(6, 5.0) as u64);
    let model = Model::load("default")?;
    let holdout: Vec<String> = synth::HELD_OUT.split(',').map(String::from).collect();
    let (labels, placements) = synth::worn_markers(&model, "cmu41", &holdout)?;
    let prior = PosePrior::for_joints(model.num_joints());
    let body = Body::new(&model);
    let s1 = Stage1Options::default();
    let mut weights = Weights::STAGE1;
    weights.init *= init;
    weights.shape *= shape;
    weights.pose *= pose;
    let mut total = 0.0;
    for seed in 1..=subjects {
        let opts = SynthOptions {
            num_frames: 720,
            fps: 120.0,
            seed,
            placement_error: placement,
            noise,
            ..SynthOptions::default()
        };
        let truth = synth::generate(&model, &labels, &placements, &prior, &opts)?;
        let fit = truth.data.select(|l| !holdout.iter().any(|h| h == l));
        let latent: Vec<DVec3> = fit
            .labels
            .iter()
            .map(|l| truth.latent[labels.iter().position(|m| m == l).expect("a label")])
            .collect();
        let frames = choose_frames(&fit.frames, num_frames, s1.min_markers, s1.seed);
        let selected: Vec<_> = frames.iter().map(|&t| fit.frames[t].clone()).collect();
        let nb = truth.betas.len();
        let mut x = truth.betas.to_vec();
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
            let faces = nearest_faces(&body, &x[..nb].into(), &markers);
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
        let v2v = 1e3 * bodykit_smpl::metrics::shape_v2v(&model, &x[..nb].into(), &truth.betas);
        println!("subject {seed}: shape v2v {v2v:.2} mm from the truth");
        total += v2v;
    }
    println!(
        "mean {:.2} mm ({num_frames} frames, λ_I ×{init}, λ_β ×{shape}, λ_θ ×{pose}, placement \
         {} mm, noise {} mm, {subjects} subjects)",
        total / subjects as f64,
        1e3 * placement,
        1e3 * noise
    );
    Ok(())
}
