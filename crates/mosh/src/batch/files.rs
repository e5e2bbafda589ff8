//! Where a batch writes: outputs mirror the input tree under the output folder, one folder per
//! subject holding its shape and, per trial, the AMASS npz, the report and the records.

use std::path::{Path, PathBuf};

use crate::batch::plan::{Plan, TrialId};

/// The output folder of a batch.
#[derive(Clone, Debug)]
pub struct Files {
    /// The output root.
    pub root: PathBuf,
}

impl Files {
    /// The files of a batch written to `root`.
    pub fn new(root: &Path) -> Files {
        Files {
            root: root.to_path_buf(),
        }
    }

    /// `plan.json`.
    pub fn plan(&self) -> PathBuf {
        self.root.join("plan.json")
    }

    /// The index, `batch.json`; its CSV twin is [`Files::index_csv`].
    pub fn index_json(&self) -> PathBuf {
        self.root.join("batch.json")
    }

    /// `batch.csv`.
    pub fn index_csv(&self) -> PathBuf {
        self.root.join("batch.csv")
    }

    /// The contact sheet, `contact_sheet.png`, or of a batch of several pages, page `page`'s
    /// `contact_sheet_<page + 1>.png`.
    pub fn contact_sheet(&self, page: usize, pages: usize) -> PathBuf {
        match pages {
            0 | 1 => self.root.join("contact_sheet.png"),
            _ => self.root.join(format!("contact_sheet_{}.png", page + 1)),
        }
    }

    /// The Slurm submissions' folder.
    pub fn slurm(&self) -> PathBuf {
        self.root.join("slurm")
    }

    /// Subject `s`'s folder.
    pub fn subject_dir(&self, plan: &Plan, s: usize) -> PathBuf {
        self.root.join(&plan.subjects[s].name)
    }

    /// `<subject>/shape.<ext>`: `npz`, `done.json`, `failed.json`, `claim`.
    pub fn shape(&self, plan: &Plan, s: usize, ext: &str) -> PathBuf {
        self.subject_dir(plan, s).join(format!("shape.{ext}"))
    }

    /// `<subject>/<trial><suffix>`: `_stageii.npz`, `_report.json`, `.done.json`,
    /// `.failed.json`, `.claim`, `.glb`, `_fit.png`.
    pub fn trial(&self, plan: &Plan, (s, t): TrialId, suffix: &str) -> PathBuf {
        let name = &plan.subjects[s].trials[t].name;
        self.subject_dir(plan, s).join(format!("{name}{suffix}"))
    }
}
