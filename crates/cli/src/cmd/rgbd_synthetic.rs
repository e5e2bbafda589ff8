//! `bodykit rgbd-synthetic`: the synthetic benchmark of `bodykit fit rgbd` (issue #9, thesis
//! Sec 4.6.1). `-o DIR` writes one capture folder per subject (`bodykit_rgbd::synth`:
//! colour/depth PNGs of two views, the background shots, `CAM.json`, `truth.json`,
//! `truth.npz`); `--evaluate DIR` compares each folder's fit (`FIT.npz`) with its truth: shape
//! v2v error (rest pose), posed v2v error per view, colour-offset error, measurement errors and
//! RMSE (`bodykit_smpl::measure`, rest pose), fit seconds (from `fit_seconds.txt` if present).
//! `bench/rgbd/README.md` says how the benchmark runs.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use bodykit_dr::raster::{best_available, CpuRasterizer, GpuRasterizer, Rasterizer};
use bodykit_rgbd::synth::{self, SynthOptions};
use bodykit_smpl::measure::{measure_shape, Measurements};
use bodykit_smpl::metrics::{posed_v2v, shape_v2v};
use bodykit_smpl::npz::read_npz;
use bodykit_smpl::{Model, Params};
use glam::DVec3;
use serde::Serialize;

/// Folder of subject `i` inside the benchmark folder.
fn subject_dir(dir: &Path, i: usize) -> PathBuf {
    dir.join(format!("subject_{i:02}"))
}

/// Seconds the fit took, written next to the fit by `bench/rgbd/run.sh`.
const FIT_SECONDS: &str = "fit_seconds.txt";

/// Goals of issue #9.
const GOAL_V2V_MM: f64 = 10.0;
const GOAL_MEASUREMENT_CM: f64 = 1.5;
const GOAL_FIT_S: f64 = 20.0;

/// Write synthetic RGB-D captures of known bodies, or evaluate fits to them.
#[derive(clap::Args)]
pub struct Args {
    /// Write the captures here, one folder `subject_NN` per subject.
    #[arg(
        short,
        long,
        required_unless_present = "evaluate",
        conflicts_with = "evaluate"
    )]
    pub output: Option<PathBuf>,
    /// Number of subjects.
    #[arg(long, default_value_t = 5)]
    pub subjects: usize,
    /// Seed of subject 0 (subject i uses seed + i).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Rasteriser: `auto` (GPU on a hardware adapter, else CPU), `cpu` or `gpu`.
    #[arg(long, default_value = "auto", value_parser = ["auto", "cpu", "gpu"])]
    pub rasterizer: String,
    /// Evaluate the fits in the subject folders of this benchmark folder.
    #[arg(long)]
    pub evaluate: Option<PathBuf>,
    /// Name of the fit file inside each subject folder.
    #[arg(long, default_value = "FIT.npz")]
    pub fit: String,
    /// Write the evaluation as JSON.
    #[arg(long)]
    pub report: Option<PathBuf>,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    super::check_outputs([args.report.as_deref()])?;
    let model = Model::load("default")?;
    if let Some(dir) = &args.evaluate {
        let report = evaluate(&model, dir, &args.fit)?;
        print!("{}", report.table());
        if let Some(path) = &args.report {
            let text = serde_json::to_string_pretty(&report)? + "\n";
            bodykit_smpl::atomic::write_bytes(path, text.as_bytes())?;
        }
        return Ok(());
    }
    let dir = args.output.as_ref().context("-o DIR or --evaluate DIR")?;
    let rasterizer = || -> anyhow::Result<Box<dyn Rasterizer + Send + Sync>> {
        Ok(match args.rasterizer.as_str() {
            "cpu" => Box::new(CpuRasterizer::default()),
            "gpu" => Box::new(GpuRasterizer::new()?),
            _ => best_available().0,
        })
    };
    for i in 0..args.subjects {
        let out = subject_dir(dir, i);
        write_subject(&model, rasterizer()?, args.seed + i as u64, &out)?;
        println!("wrote {}", out.display());
    }
    Ok(())
}

/// Synthesises the capture of seed `seed` and writes it to `dir`.
fn write_subject(
    model: &Model,
    rasterizer: Box<dyn Rasterizer + Send + Sync>,
    seed: u64,
    dir: &Path,
) -> anyhow::Result<()> {
    let opts = SynthOptions {
        seed,
        ..SynthOptions::default()
    };
    let capture = synth::synthesize(model, rasterizer, &opts)
        .with_context(|| format!("synthesising subject seed {seed}"))?;
    capture
        .write(dir)
        .with_context(|| format!("writing {}", dir.display()))?;
    Ok(())
}

/// Errors of one subject's fit.
#[derive(Clone, Debug, Serialize)]
struct SubjectResult {
    subject: String,
    /// Mean vertex distance of the rest-pose shapes (mm).
    shape_v2v_mm: f64,
    /// Mean over views of the posed vertex distance (mm).
    posed_v2v_mm: f64,
    /// |fitted − true colour-camera offset| (mm), when the fit has `color_offset`.
    color_offset_mm: Option<f64>,
    /// Fit time (s), when `fit_seconds.txt` is present.
    fit_s: Option<f64>,
    truth: Measurements,
    fit: Measurements,
}

/// The evaluation of every fitted subject of a benchmark folder.
#[derive(Debug, Serialize)]
struct Report {
    subjects: Vec<SubjectResult>,
    /// Subject folders without a fit file.
    missing: Vec<String>,
    mean_shape_v2v_mm: f64,
    mean_posed_v2v_mm: f64,
    /// RMSE over subjects per measurement (cm), in `Measurements::NAMES` order.
    rmse_cm: Vec<(String, f64)>,
    mean_fit_s: Option<f64>,
}

/// Reads truth and fit of every `subject_*` folder in `dir` (fit file `fit_name`).
fn evaluate(model: &Model, dir: &Path, fit_name: &str) -> anyhow::Result<Report> {
    let mut folders: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("reading {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join(synth::TRUTH_NPZ).is_file())
        .collect();
    folders.sort();
    if folders.is_empty() {
        bail!(
            "{}: no subject folders with {} (write them with `bodykit rgbd-synthetic -o {}`)",
            dir.display(),
            synth::TRUTH_NPZ,
            dir.display()
        );
    }
    let mut subjects = Vec::new();
    let mut missing = Vec::new();
    for folder in &folders {
        let name = folder
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let fit_path = folder.join(fit_name);
        if !fit_path.is_file() {
            missing.push(name);
            continue;
        }
        subjects.push(
            evaluate_subject(model, folder, &fit_path, name)
                .with_context(|| format!("evaluating {}", fit_path.display()))?,
        );
    }
    if subjects.is_empty() {
        bail!("{}: no subject folder has a {fit_name}", dir.display());
    }
    let n = subjects.len() as f64;
    let mean = |f: fn(&SubjectResult) -> f64| subjects.iter().map(f).sum::<f64>() / n;
    let rmse_cm = Measurements::NAMES
        .iter()
        .enumerate()
        .map(|(k, name)| {
            let se: f64 = subjects
                .iter()
                .map(|s| (s.fit.values()[k] - s.truth.values()[k]).powi(2))
                .sum();
            (name.to_string(), (se / n).sqrt())
        })
        .collect();
    let times: Vec<f64> = subjects.iter().filter_map(|s| s.fit_s).collect();
    Ok(Report {
        mean_shape_v2v_mm: mean(|s| s.shape_v2v_mm),
        mean_posed_v2v_mm: mean(|s| s.posed_v2v_mm),
        rmse_cm,
        mean_fit_s: (!times.is_empty()).then(|| times.iter().sum::<f64>() / times.len() as f64),
        subjects,
        missing,
    })
}

/// Compares the fit at `fit_path` with the truth in `folder`.
fn evaluate_subject(
    model: &Model,
    folder: &Path,
    fit_path: &Path,
    subject: String,
) -> anyhow::Result<SubjectResult> {
    let truth_path = folder.join(synth::TRUTH_NPZ);
    let truth_fields = read_npz(&truth_path)?;
    let truth = Params::from_fields(&truth_fields, &truth_path.display().to_string())?;
    let fit_fields = read_npz(fit_path)?;
    let fit = Params::from_fields(&fit_fields, &fit_path.display().to_string())?;
    if fit.num_bodies() != truth.num_bodies() {
        bail!(
            "{} poses, but the capture has {} views",
            fit.num_bodies(),
            truth.num_bodies()
        );
    }
    let (fit_betas, true_betas) = (fit.betas_for(0, model), truth.betas_for(0, model));
    let mut posed = 0.0;
    for v in 0..truth.num_bodies() {
        posed += posed_v2v(
            model,
            (
                fit.betas_for(v, model),
                fit.pose_for(v, model)?,
                DVec3::from(fit.trans[v]),
            ),
            (
                truth.betas_for(v, model),
                truth.pose_for(v, model)?,
                DVec3::from(truth.trans[v]),
            ),
        )?;
    }
    let offset = |fields: &std::collections::HashMap<_, _>| {
        bodykit_smpl::npz::expect_array(fields, "", "color_offset")
            .ok()
            .filter(|a| a.data.len() == 3)
            .map(|a| DVec3::new(a.data[0], a.data[1], a.data[2]))
    };
    let color_offset_mm = match (offset(&fit_fields), offset(&truth_fields)) {
        (Some(a), Some(b)) => Some(1000.0 * a.distance(b)),
        _ => None,
    };
    let fit_s = std::fs::read_to_string(folder.join(FIT_SECONDS))
        .ok()
        .and_then(|t| t.trim().parse().ok());
    Ok(SubjectResult {
        subject,
        shape_v2v_mm: 1000.0 * shape_v2v(model, fit_betas, true_betas),
        posed_v2v_mm: 1000.0 * posed / truth.num_bodies() as f64,
        color_offset_mm,
        fit_s,
        truth: measure_shape(model, true_betas)?,
        fit: measure_shape(model, fit_betas)?,
    })
}

impl Report {
    /// A Markdown table: per subject errors (measurements: fit − truth, cm), then RMSE and the
    /// issue's goals.
    fn table(&self) -> String {
        let opt = |v: Option<f64>, prec: usize| v.map_or("-".into(), |v| format!("{v:.prec$}"));
        let mut s = format!(
            "| subject | shape v2v mm | posed v2v mm | offset mm | fit s | {} |\n|---|---:|---:|---:|---:|{}\n",
            Measurements::NAMES.join(" cm | ") + " cm",
            "---:|".repeat(Measurements::NAMES.len())
        );
        for r in &self.subjects {
            let diffs: Vec<String> = r
                .fit
                .values()
                .iter()
                .zip(r.truth.values())
                .map(|(f, t)| format!("{:+.2}", f - t))
                .collect();
            s += &format!(
                "| {} | {:.2} | {:.2} | {} | {} | {} |\n",
                r.subject,
                r.shape_v2v_mm,
                r.posed_v2v_mm,
                opt(r.color_offset_mm, 1),
                opt(r.fit_s, 1),
                diffs.join(" | ")
            );
        }
        let rmse: Vec<String> = self
            .rmse_cm
            .iter()
            .map(|(_, e)| format!("{e:.2}"))
            .collect();
        s += &format!(
            "| mean / RMSE | {:.2} | {:.2} | | {} | {} |\n",
            self.mean_shape_v2v_mm,
            self.mean_posed_v2v_mm,
            opt(self.mean_fit_s, 1),
            rmse.join(" | ")
        );
        let worst = self.rmse_cm.iter().map(|(_, e)| *e).fold(0.0, f64::max);
        let pass = |ok: bool| if ok { "met" } else { "NOT met" };
        s += &format!(
            "\ngoals: shape v2v ≤ {GOAL_V2V_MM} mm {}; every measurement RMSE ≤ {GOAL_MEASUREMENT_CM} cm {} (worst {worst:.2}); fit ≤ {GOAL_FIT_S} s {}\n",
            pass(self.mean_shape_v2v_mm <= GOAL_V2V_MM),
            pass(worst <= GOAL_MEASUREMENT_CM),
            self.mean_fit_s.map_or("(no timings)", |t| pass(t <= GOAL_FIT_S)),
        );
        if !self.missing.is_empty() {
            s += &format!("no fit in: {}\n", self.missing.join(", "));
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use bodykit_smpl::npz::write_f32_npz;

    /// Writes `params` (one β row, per-view poses and trans) as a FIT.npz.
    fn write_fit(path: &Path, betas: &[f64], truth: &Params, offset: [f64; 3]) {
        let f = |v: &[f64]| v.iter().map(|&x| x as f32).collect::<Vec<f32>>();
        let views = truth.num_bodies() as u64;
        let trans: Vec<f64> = truth.trans.iter().flatten().copied().collect();
        write_f32_npz(
            path,
            &[
                ("betas", &[betas.len() as u64][..], &f(betas)),
                (
                    "poses",
                    &[views, truth.pose_dim as u64][..],
                    &f(&truth.poses),
                ),
                ("trans", &[views, 3][..], &f(&trans)),
                ("color_offset", &[3][..], &f(&offset)),
            ],
        )
        .unwrap();
    }

    /// The truth as its own fit scores zero; a perturbed truth scores what measuring and
    /// comparing the perturbed shape directly gives; a folder without a fit is reported missing.
    #[test]
    fn evaluation_of_truth_and_perturbed_truth() {
        let model = Model::load("default").unwrap();
        let dir = tempfile::tempdir().unwrap();
        for i in 0..3 {
            let d = subject_dir(dir.path(), i);
            write_subject(
                &model,
                Box::new(CpuRasterizer::default()),
                10 + i as u64,
                &d,
            )
            .unwrap();
        }
        let truth_of = |i: usize| {
            let d = subject_dir(dir.path(), i);
            let fields = read_npz(&d.join(synth::TRUTH_NPZ)).unwrap();
            let offset = fields["color_offset"].clone();
            let offset = match offset {
                bodykit_smpl::array::Field::Array(a) => [a.data[0], a.data[1], a.data[2]],
                _ => panic!("color_offset"),
            };
            (Params::from_fields(&fields, "truth").unwrap(), offset, d)
        };
        let (t0, o0, d0) = truth_of(0);
        write_fit(&d0.join("FIT.npz"), &t0.betas[..t0.num_betas], &t0, o0);
        let (t1, o1, d1) = truth_of(1);
        let mut betas = t1.betas[..t1.num_betas].to_vec();
        betas[0] += 0.3;
        betas[2] -= 0.2;
        write_fit(
            &d1.join("FIT.npz"),
            &betas,
            &t1,
            [o1[0] + 0.003, o1[1], o1[2] - 0.004],
        );
        std::fs::write(d1.join(FIT_SECONDS), "12.5\n").unwrap();

        let report = evaluate(&model, dir.path(), "FIT.npz").unwrap();
        assert_eq!(report.missing, ["subject_02"]);
        let [r0, r1] = &report.subjects[..] else {
            panic!("{report:?}")
        };
        assert!(r0.shape_v2v_mm < 1e-3 && r0.posed_v2v_mm < 1e-3, "{r0:?}");
        assert!(r0.color_offset_mm.unwrap() < 1e-3);
        for (a, b) in r0.fit.values().iter().zip(r0.truth.values()) {
            assert!((a - b).abs() < 1e-9);
        }
        assert!(r1.shape_v2v_mm > 1.0 && r1.posed_v2v_mm > 1.0, "{r1:?}");
        assert!((r1.color_offset_mm.unwrap() - 5.0).abs() < 1e-3);
        assert_eq!(r1.fit_s, Some(12.5));
        // FIT.npz holds f32
        let want = measure_shape(&model, &betas).unwrap();
        for (a, b) in r1.fit.values().iter().zip(want.values()) {
            assert!((a - b).abs() < 1e-5, "{:?} vs {want:?}", r1.fit);
        }
        let height_rmse = ((r1.fit.height - r1.truth.height).powi(2) / 2.0).sqrt();
        assert!((report.rmse_cm[0].1 - height_rmse).abs() < 1e-9);
        assert!(height_rmse > 0.5, "{height_rmse}");
        let table = report.table();
        assert!(
            table.contains("subject_01") && table.contains("no fit in: subject_02"),
            "{table}"
        );
    }
}
