//! `bodykit c3d info|export`: what a C3D file holds, and its markers as an AMASS-style npz.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::Context;
use bodykit_c3d::{C3d, Points};
use bodykit_io::npz::{write_npz, Compression};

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
            export_npz(&c3d.points, &output)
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
    use std::fmt::Write;
    let p = &c3d.points;
    let mut s = String::new();
    // Writing to a String cannot fail.
    let mut line = |text: String| writeln!(s, "{text}").expect("string write");
    line(format!("file        {}", file.display()));
    line(format!("processor   {:?}", c3d.processor));
    line(format!("points      {}", p.n_points()));
    line(format!("rate        {} Hz", p.rate));
    line(format!(
        "frames      {} ({}..={})",
        p.n_frames,
        p.first_frame,
        p.last_frame()
    ));
    if p.declared_frames > p.n_frames {
        line(format!(
            "warning     the file declares {} frames but holds only {}",
            p.declared_frames, p.n_frames
        ));
    }
    line(format!("units       {}", p.units));
    line(format!(
        "missing     {:.1}% of samples",
        100.0 * p.invalid_fraction()
    ));
    if p.n_points() > 0 {
        let width = p.labels.iter().map(|l| l.len()).max().unwrap_or(0).max(5);
        line(format!(
            "\n{:>4}  {:<width$}  {:<8}  missing",
            "#", "label", "kind"
        ));
        let rows = p
            .labels
            .iter()
            .zip(&p.kinds)
            .zip(p.invalid_fraction_per_point());
        for (i, ((label, kind), invalid)) in rows.enumerate() {
            let kind = kind.to_string();
            line(format!(
                "{i:>4}  {label:<width$}  {kind:<8}  {:>5.1}%",
                100.0 * invalid
            ));
        }
    }
    s
}

/// Writes the npz atomically, or to stdout for `-` ([`bodykit_io::atomic`]).
fn export_npz(p: &Points, path: &Path) -> Result<(), bodykit_io::Error> {
    let (t, m) = (p.n_frames as u64, p.n_points() as u64);
    let positions: Vec<f64> = p.positions.iter().flatten().copied().collect();
    write_npz(path, Compression::Deflated, |npz| {
        npz.array("marker_data", &[t, m, 3], &positions)?;
        npz.strings("marker_labels", &[m], &p.labels)?;
        npz.array("mocap_framerate", &[], &[p.rate])
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The exported npz read back holds the file's positions, labels and rate.
    #[test]
    fn export_round_trips_through_npz() {
        let p = C3d::read(bodykit_testdata::test_data("mocap/ezc3d_BTS.c3d"))
            .unwrap()
            .points;
        let out =
            std::env::temp_dir().join(format!("bodykit-c3d-export-{}.npz", std::process::id()));
        export_npz(&p, &out).unwrap();
        let npz = bodykit_io::npz::read_npz(&out).unwrap();
        let data = bodykit_io::npz::expect_array(&npz, "", "marker_data").unwrap();
        assert_eq!(data.shape, [p.n_frames, p.n_points(), 3]);
        let expected: Vec<f64> = p.positions.iter().flatten().copied().collect();
        assert_eq!(data.data.len(), expected.len());
        assert!(data
            .data
            .iter()
            .zip(&expected)
            .all(|(a, b)| a == b || a.is_nan() && b.is_nan()));
        assert!(
            data.data.iter().any(|v| v.is_nan()),
            "BTS has missing samples"
        );
        assert_eq!(
            npz["marker_labels"],
            bodykit_io::Field::Text(p.labels.clone())
        );
        let rate = bodykit_io::npz::expect_array(&npz, "", "mocap_framerate").unwrap();
        assert_eq!(rate.data, vec![p.rate]);
        std::fs::remove_file(&out).unwrap();
    }
}
