//! Writes a ground-truth model and registrations for trying `bodykit train smpl` / `train eval`:
//! `truth.npz` (the truth model), `multipose.npz` (S_p subjects × P poses, default 20 × 30),
//! `multishape.npz` (S subjects, default 500, mild poses) and `heldout.npz` (6 new subjects × 4
//! poses), all with 1 mm noise; VERTICES reduces the mesh (default: all).
//!
//!     cargo run --release -p bodykit-train --example ground_truth_data -- OUT_DIR [S] [VERTICES] [S_p] [P]

use bodykit_train::ground_truth::{self, DataSettings, TruthSettings};
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let out = PathBuf::from(
        args.next()
            .ok_or("usage: ground_truth_data OUT_DIR [S] [VERTICES] [S_p] [P]")?,
    );
    let mut number = |default: usize| args.next().map_or(Ok(default), |s| s.parse::<usize>());
    let subjects = number(500)?;
    let vertices = Some(number(usize::MAX)?).filter(|&v| v != usize::MAX);
    let (pose_subjects, poses) = (number(20)?, number(30)?);
    std::fs::create_dir_all(&out)?;
    let base = bodykit_smpl::Model::load("default")?;
    let truth = ground_truth::truth_model(
        &base,
        &TruthSettings {
            vertices,
            ..TruthSettings::default()
        },
    )?;
    truth.save_npz(&out.join("truth.npz"))?;
    let sets = [
        (
            "multipose.npz",
            DataSettings::multi_pose(pose_subjects, poses, 1),
        ),
        ("multishape.npz", DataSettings::multi_shape(subjects, 2)),
        (
            "heldout.npz",
            DataSettings {
                first_subject: 100_000,
                pose_scale: 0.5,
                ..DataSettings::multi_pose(6, 4, 3)
            },
        ),
    ];
    for (name, settings) in sets {
        let data = ground_truth::generate(&truth, &settings)?;
        data.registrations.save_npz(&out.join(name))?;
        println!(
            "wrote {} ({} registrations)",
            out.join(name).display(),
            data.registrations.len()
        );
    }
    Ok(())
}
