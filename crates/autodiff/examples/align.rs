//! Rigid+scale point-set alignment with the dogleg solver: the bodykit side of
//! `bench/peers/chumpy_align.py`.
//!
//! `cargo run --release -p bodykit-autodiff --example align -- [--n N] [--seed S]
//! [--repeat K] [--write FILE] [--api array|scalar]` generates the data (deterministic), optionally writes
//! it for the peer (little-endian f64: N, source N×3, target N×3), solves it K times and
//! prints the median wall time, iterations and the solution. `--api array` (default)
//! writes the residuals as a chumpy-style [`Array`](bodykit_autodiff::Array) expression,
//! `--api scalar` once over `Scalar` for dual numbers (Ceres style).

use bodykit_autodiff::problems::AlignmentData;
use bodykit_autodiff::{dogleg, DoglegOptions};
use std::time::Instant;

fn arg(args: &[String], name: &str) -> Option<String> {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1).cloned())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = arg(&args, "--n").map_or(Ok(10_000), |v| v.parse())?;
    let seed: u64 = arg(&args, "--seed").map_or(Ok(1), |v| v.parse())?;
    let repeat: usize = arg(&args, "--repeat").map_or(Ok(20), |v| v.parse())?;
    let api = arg(&args, "--api").unwrap_or_else(|| "array".into());
    let data = AlignmentData::synthetic(seed, n);
    if let Some(path) = arg(&args, "--write") {
        let mut bytes = Vec::with_capacity(8 * (1 + 6 * n));
        bytes.extend((n as f64).to_le_bytes());
        for p in data.source.iter().chain(&data.target) {
            p.iter().for_each(|v| bytes.extend(v.to_le_bytes()));
        }
        let tmp = format!("{path}.tmp");
        std::fs::write(&tmp, bytes)?;
        std::fs::rename(&tmp, &path)?;
    }
    let opts = DoglegOptions {
        max_iter: 50,
        e_3: 1e-10,
        ..Default::default()
    };
    let mut times = Vec::with_capacity(repeat);
    let mut report = None;
    for _ in 0..repeat.max(1) {
        let start = Instant::now();
        let r = match api.as_str() {
            "array" => dogleg(&data.problem()?, &AlignmentData::x0(), &opts)?,
            "scalar" => dogleg(&data.problem_scalar(), &AlignmentData::x0(), &opts)?,
            other => return Err(format!("--api must be array or scalar, not {other}").into()),
        };
        times.push(start.elapsed().as_secs_f64());
        report = Some(r);
    }
    times.sort_by(f64::total_cmp);
    let r = report.ok_or("no solve ran")?;
    println!("median_seconds {:.6e}", times[times.len() / 2]);
    println!("iterations {}", r.iterations);
    println!("termination {:?}", r.termination);
    println!("final_cost {:.9e}", r.final_cost);
    let x: Vec<String> = r.x.iter().map(|v| format!("{v:.9}")).collect();
    println!("x {}", x.join(" "));
    Ok(())
}
