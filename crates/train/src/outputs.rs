//! The files the training jobs write, all named from one path: checked writable before the long
//! work starts, and written only once everything is computed, each atomically, so an
//! interrupted run leaves the previous files untouched.

use std::path::{Path, PathBuf};

use bodykit_io::atomic::{check_not_stdout, check_writable};

use crate::default_model::DefaultModels;
use crate::evaluation::EvalReport;
use crate::{report, Result};

/// `train default-model`'s files: the three models and their reports.
pub struct DefaultModelFiles {
    /// Neutral, female and male models (`.bkm`).
    pub models: [PathBuf; 3],
    /// `-components.csv`, `-joints.csv`, `-components-error.png`, `-components.png`,
    /// `-segmentation.png`, `-correctives.csv` and `-correctives.png`, after the output's stem.
    pub reports: [PathBuf; 7],
}

impl DefaultModelFiles {
    /// The files for neutral model `output` (`<stem>-female.bkm` and `<stem>-male.bkm` beside
    /// it), the reports in `reports` (default: beside `output`).
    pub fn new(output: &Path, reports: Option<&Path>) -> DefaultModelFiles {
        let report = |suffix: &str| {
            let path = beside(output, suffix);
            match reports {
                Some(dir) => dir.join(path.file_name().unwrap_or_default()),
                None => path,
            }
        };
        DefaultModelFiles {
            models: [
                output.to_path_buf(),
                beside(output, "-female.bkm"),
                beside(output, "-male.bkm"),
            ],
            reports: [
                "-components.csv",
                "-joints.csv",
                "-components-error.png",
                "-components.png",
                "-segmentation.png",
                "-correctives.csv",
                "-correctives.png",
            ]
            .map(report),
        }
    }

    /// Every file.
    pub fn all(&self) -> impl Iterator<Item = &Path> {
        self.models
            .iter()
            .chain(&self.reports)
            .map(PathBuf::as_path)
    }

    /// Errors unless every file can be written (none of them to stdout: they are many).
    pub fn check(&self) -> Result<()> {
        self.all()
            .try_for_each(|p| Ok(check_not_stdout(p).and_then(|()| check_writable(p))?))
    }

    /// Writes the models and reports of `built`.
    pub fn write(&self, built: &DefaultModels) -> Result<()> {
        for (model, path) in [&built.neutral, &built.female, &built.male]
            .iter()
            .zip(&self.models)
        {
            bodykit_smpl::compact::save(model, path)?;
        }
        let [csv, joints, chart, comps, seg, corr, heat] = &self.reports;
        let reports = &built.reports;
        report::save_text(csv, &report::components_csv(reports))?;
        report::save_text(joints, &report::joints_csv(reports))?;
        report::components_chart(reports).save_png(chart)?;
        report::components_figure(&built.neutral, 3, 256)?.save_png(comps)?;
        report::segmentation_figure(&built.neutral, 384)?.save_png(seg)?;
        report::save_text(corr, &report::correctives_csv(reports))?;
        let neutral_errors = &reports[2].correctives.held_out.per_vertex;
        report::correctives_figure(&built.neutral, neutral_errors, 384)?.save_png(heat)?;
        Ok(())
    }
}

/// `train eval`'s report: JSON, with `<stem>.csv` and `<stem>.png` (the chart) beside it.
pub struct EvalFiles {
    /// The JSON report.
    pub json: PathBuf,
    /// Its table.
    pub csv: PathBuf,
    /// Its chart.
    pub png: PathBuf,
}

impl EvalFiles {
    /// The files for JSON report `json`.
    pub fn new(json: &Path) -> EvalFiles {
        EvalFiles {
            json: json.to_path_buf(),
            csv: json.with_extension("csv"),
            png: json.with_extension("png"),
        }
    }

    /// Errors unless every file can be written (the report to stdout alone is not: its table
    /// and chart go beside it).
    pub fn check(&self) -> Result<()> {
        [&self.json, &self.csv, &self.png]
            .into_iter()
            .try_for_each(|p| Ok(check_not_stdout(p).and_then(|()| check_writable(p))?))
    }

    /// Writes `report`.
    pub fn write(&self, report: &EvalReport) -> Result<()> {
        let text = serde_json::to_string_pretty(&report.json()).expect("JSON values serialise");
        report::save_text(&self.json, &text)?;
        report::save_text(&self.csv, &report.csv())?;
        report.chart().save_png(&self.png)?;
        Ok(())
    }
}

/// `dir/<stem><suffix>` for the output file's stem.
fn beside(output: &Path, suffix: &str) -> PathBuf {
    let stem = output
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "default".into());
    output.with_file_name(format!("{stem}{suffix}"))
}
