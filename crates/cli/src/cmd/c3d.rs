//! `bodykit c3d info|export`: what a C3D file holds, and its markers as an AMASS-style npz
//! ([`bodykit_mosh::marker_npz`]).

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::Context;
use bodykit_c3d::C3d;

#[derive(clap::Subcommand)]
pub enum Command {
    /// Labels, rate, frame range, units and the fraction of missing samples per label.
    Info {
        file: PathBuf,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// Write the points as npz: marker_data (T,M,3) metres with NaN where missing,
    /// marker_labels (M,), mocap_framerate (`-o -` writes it to stdout).
    Export {
        file: PathBuf,
        #[arg(short, long, value_name = "MARKERS.npz")]
        output: PathBuf,
    },
}

/// Reads a C3D file, saying on stderr what it read with a repair (a label that is not UTF-8).
pub fn read(path: &Path) -> anyhow::Result<C3d> {
    let c3d = C3d::read(path)?;
    for warning in &c3d.warnings {
        eprintln!("warning: {}: {warning}", path.display());
    }
    Ok(c3d)
}

pub fn run(command: Command) -> anyhow::Result<()> {
    match command {
        Command::Info { file, json } => {
            let c3d = read(&file)?;
            let text = if json {
                serde_json::to_string_pretty(&info_json(&file, &c3d))? + "\n"
            } else {
                info_text(&file, &c3d)
            };
            let mut stdout = std::io::stdout().lock();
            match stdout.write_all(text.as_bytes()) {
                // `bodykit c3d info f.c3d | head` is fine.
                Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
                other => Ok(other?),
            }
        }
        Command::Export { file, output } => {
            let c3d = read(&file)?;
            bodykit_mosh::marker_npz::write(&c3d.points, &output)
                .with_context(|| format!("{}: cannot write markers", output.display()))?;
            let p = &c3d.points;
            eprintln!(
                "{}: {} frames x {} points at {} Hz",
                output.display(),
                p.n_frames,
                p.n_points(),
                p.rate
            );
            Ok(())
        }
    }
}

fn info_json(file: &Path, c3d: &C3d) -> serde_json::Value {
    let p = &c3d.points;
    let points: Vec<_> = p
        .labels
        .iter()
        .zip(&p.descriptions)
        .zip(&p.kinds)
        .zip(p.invalid_fraction_per_point())
        .map(|(((label, description), kind), invalid)| {
            serde_json::json!({
                "label": label,
                "description": description,
                "kind": kind.to_string(),
                "invalid_fraction": invalid,
            })
        })
        .collect();
    serde_json::json!({
        "file": file.display().to_string(),
        "processor": format!("{:?}", c3d.processor),
        "rate": p.rate,
        "first_frame": p.first_frame,
        "last_frame": p.last_frame(),
        "n_frames": p.n_frames,
        "declared_frames": p.declared_frames,
        "units": p.units,
        "n_points": p.n_points(),
        "invalid_fraction": p.invalid_fraction(),
        "points": points,
    })
}

fn info_text(file: &Path, c3d: &C3d) -> String {
    let p = &c3d.points;
    let mut s = format!(
        "file        {}\n\
         processor   {:?}\n\
         points      {}\n\
         rate        {} Hz\n\
         frames      {} ({}..={})\n",
        file.display(),
        c3d.processor,
        p.n_points(),
        p.rate,
        p.n_frames,
        p.first_frame,
        p.last_frame()
    );
    if p.declared_frames > p.n_frames {
        s += &format!(
            "warning     the file declares {} frames but holds only {}\n",
            p.declared_frames, p.n_frames
        );
    }
    s += &format!("units       {}\n", p.units);
    s += &format!(
        "missing     {:.1}% of samples\n",
        100.0 * p.invalid_fraction()
    );
    if p.n_points() > 0 {
        let width = p.labels.iter().map(|l| l.len()).max().unwrap_or(0).max(5);
        s += &format!(
            "\n{:>4}  {:<width$}  {:<8}  missing\n",
            "#", "label", "kind"
        );
        let rows = p.labels.iter().zip(&p.kinds);
        for (i, ((label, kind), invalid)) in rows.zip(p.invalid_fraction_per_point()).enumerate() {
            // PointKind's Display ignores widths: pad its string.
            let kind = kind.to_string();
            s += &format!(
                "{i:>4}  {label:<width$}  {kind:<8}  {:>5.1}%\n",
                100.0 * invalid
            );
        }
    }
    s
}
