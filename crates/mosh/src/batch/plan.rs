//! The job list of a batch: subjects, each with the trials whose frames its stage I pools and
//! the settings they share, read from an AMASS-style folder tree
//! (`<dataset>/<subject>/<trial>.c3d`) or a manifest CSV, and kept as `plan.json`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::job::GenderChoice;
use crate::MoshError;

/// What every trial of one subject shares, since stage I fits them together.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Settings {
    /// Body model: `default` or a model file.
    pub model: String,
    /// Gender of the default model: `auto`, `female`, `male` or `neutral`.
    pub gender: String,
    /// Marker layout name or file; `None`: the model's CMU 41-marker set.
    pub markerset: Option<String>,
    /// Labels held out of the fit, only measured.
    pub holdout: Vec<String>,
    /// Stage I's random frames, drawn across the subject's trials.
    pub shape_frames: usize,
    /// Seed of that draw, so that every run of a plan fits the same frames.
    pub seed: u64,
    /// Also estimate per-frame soft-tissue deviations in stage II.
    pub soft_tissue: bool,
}

/// One capture.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Trial {
    /// File name without `.c3d`; outputs are named after it.
    pub name: String,
    /// The C3D file.
    pub c3d: PathBuf,
}

/// One subject: its folder relative to the batch's output, settings and trials.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Subject {
    /// `<dataset>/<subject>` (or the manifest's subject), the output folder under the batch's.
    pub name: String,
    /// Settings shared by the trials.
    pub settings: Settings,
    /// Trials in name order.
    pub trials: Vec<Trial>,
}

/// Views of each fit written beside its npz and report, if asked for. They are not settings of
/// the fit: asking for them later refits only the trials that lack them, never a stage I.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Views {
    /// `<trial>.glb`: the animated body.
    pub glb: bool,
    /// `<trial>_fit.png`: the body at three frames with observed and simulated markers.
    pub png: bool,
}

/// The whole batch.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// Subjects in name order.
    pub subjects: Vec<Subject>,
    /// Views written per trial.
    #[serde(default)]
    pub views: Views,
}

/// One trial of a plan: subject index and trial index.
pub type TrialId = (usize, usize);

impl Plan {
    /// The plan of `input`: a folder (every `.c3d` below it, its parent folder naming the
    /// subject) or a manifest `.csv`; `defaults` apply where the manifest gives no value.
    pub fn read(input: &Path, defaults: &Settings) -> Result<Plan, MoshError> {
        let rows = if input.is_dir() {
            tree_rows(input, defaults)?
        } else {
            manifest_rows(input, defaults)?
        };
        if rows.is_empty() {
            return Err(MoshError::Input(format!(
                "{}: no C3D files found",
                input.display()
            )));
        }
        Plan::from_rows(rows)
    }

    /// Groups `(subject, settings, trial)` rows by subject; a trial whose settings differ from
    /// its subject's first one is an error naming both.
    fn from_rows(rows: Vec<(String, Settings, Trial)>) -> Result<Plan, MoshError> {
        let mut subjects: BTreeMap<String, Subject> = BTreeMap::new();
        for (name, settings, trial) in rows {
            if let Err(e) = settings.gender.parse::<GenderChoice>() {
                return Err(MoshError::Input(format!("{}: {e}", trial.c3d.display())));
            }
            let subject = subjects.entry(name.clone()).or_insert_with(|| Subject {
                name: name.clone(),
                settings: settings.clone(),
                trials: Vec::new(),
            });
            if subject.settings != settings {
                return Err(MoshError::Input(format!(
                    "subject {name}: trial {} has settings {settings:?}, but trial {} has {:?}; \
                     a subject's trials share stage I, so they must agree",
                    trial.c3d.display(),
                    subject.trials[0].c3d.display(),
                    subject.settings
                )));
            }
            if subject.trials.iter().any(|t| t.name == trial.name) {
                return Err(MoshError::Input(format!(
                    "subject {name}: two trials named {}",
                    trial.name
                )));
            }
            subject.trials.push(trial);
        }
        let mut subjects: Vec<Subject> = subjects.into_values().collect();
        subjects
            .iter_mut()
            .for_each(|s| s.trials.sort_by(|a, b| a.name.cmp(&b.name)));
        Ok(Plan {
            subjects,
            views: Views::default(),
        })
    }

    /// Every trial, subject by subject.
    pub fn trial_ids(&self) -> Vec<TrialId> {
        (self.subjects.iter().enumerate())
            .flat_map(|(s, subj)| (0..subj.trials.len()).map(move |t| (s, t)))
            .collect()
    }

    /// Number of trials.
    pub fn num_trials(&self) -> usize {
        self.subjects.iter().map(|s| s.trials.len()).sum()
    }

    /// `subject/trial`, as logs and the index name a trial.
    pub fn trial_name(&self, (s, t): TrialId) -> String {
        format!(
            "{}/{}",
            self.subjects[s].name, self.subjects[s].trials[t].name
        )
    }

    /// The plan as pretty JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("plan serialises") + "\n"
    }

    /// Reads `plan.json`.
    pub fn load(path: &Path) -> Result<Plan, MoshError> {
        let text = std::fs::read_to_string(path).map_err(|source| MoshError::Io {
            path: path.display().to_string(),
            source,
        })?;
        serde_json::from_str(&text)
            .map_err(|e| MoshError::Input(format!("{}: not a batch plan: {e}", path.display())))
    }
}

/// Every `.c3d` under `root` (sorted, symlinks not followed), subject = its parent folder
/// relative to `root` (`.` for files directly in it).
fn tree_rows(
    root: &Path,
    defaults: &Settings,
) -> Result<Vec<(String, Settings, Trial)>, MoshError> {
    let mut files = Vec::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(dir) = stack.pop() {
        let io = |source| MoshError::Io {
            path: dir.display().to_string(),
            source,
        };
        for entry in std::fs::read_dir(&dir).map_err(io)? {
            let path = entry.map_err(io)?.path();
            let kind = std::fs::symlink_metadata(&path).map_err(io)?.file_type();
            if kind.is_dir() {
                stack.push(path);
            } else if path
                .extension()
                .is_some_and(|e| e.eq_ignore_ascii_case("c3d"))
            {
                files.push(path);
            }
        }
    }
    files.sort();
    Ok(files
        .into_iter()
        .map(|path| {
            let parent = path.parent().and_then(|p| p.strip_prefix(root).ok());
            let subject = parent
                .map(|p| p.display().to_string())
                .filter(|s| !s.is_empty())
                .unwrap_or_else(|| ".".into());
            (subject, defaults.clone(), trial_of(path))
        })
        .collect())
}

/// The trial of C3D file `path`.
fn trial_of(c3d: PathBuf) -> Trial {
    let name = c3d
        .file_stem()
        .map_or_else(String::new, |s| s.to_string_lossy().into_owned());
    Trial { name, c3d }
}

/// Columns a manifest may have; `path` and `subject` are required.
const COLUMNS: [&str; 6] = [
    "path",
    "subject",
    "gender",
    "markerset",
    "holdout",
    "options",
];

/// Rows of a manifest CSV: a header naming [`COLUMNS`], then one row per trial; relative paths
/// are relative to the manifest. `holdout` is `;`-separated labels, `options` `;`-separated
/// `soft_tissue=true|false`, `shape_frames=N`, `model=M`. Empty cells take `defaults`.
fn manifest_rows(
    manifest: &Path,
    defaults: &Settings,
) -> Result<Vec<(String, Settings, Trial)>, MoshError> {
    let file = manifest.display().to_string();
    let text = std::fs::read_to_string(manifest).map_err(|source| MoshError::Io {
        path: file.clone(),
        source,
    })?;
    let bad = |line: usize, what: String| MoshError::Input(format!("{file}:{line}: {what}"));
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let header: Vec<String> = match lines.next() {
        Some((_, h)) => h.split(',').map(|c| c.trim().to_lowercase()).collect(),
        None => return Ok(Vec::new()),
    };
    for h in &header {
        if !COLUMNS.contains(&h.as_str()) {
            return Err(bad(
                1,
                format!("unknown column {h:?}; columns: {}", COLUMNS.join(", ")),
            ));
        }
    }
    let col = |name: &str| header.iter().position(|h| h == name);
    let (Some(path_col), Some(subject_col)) = (col("path"), col("subject")) else {
        return Err(bad(1, "the header needs columns path and subject".into()));
    };
    let base = manifest.parent().unwrap_or(Path::new("."));
    let mut rows = Vec::new();
    for (i, line) in lines {
        let cells: Vec<&str> = line.split(',').map(str::trim).collect();
        if cells.len() != header.len() {
            return Err(bad(
                i + 1,
                format!("{} cells, the header has {}", cells.len(), header.len()),
            ));
        }
        let cell = |name: &str| col(name).map(|c| cells[c]).filter(|c| !c.is_empty());
        let mut settings = defaults.clone();
        if let Some(g) = cell("gender") {
            settings.gender = g.to_string();
        }
        if let Some(m) = cell("markerset") {
            settings.markerset = Some(m.to_string());
        }
        if let Some(h) = cell("holdout") {
            settings.holdout = h.split(';').map(|s| s.trim().to_string()).collect();
        }
        for option in cell("options").into_iter().flat_map(|o| o.split(';')) {
            set_option(&mut settings, option.trim()).map_err(|e| bad(i + 1, e))?;
        }
        let path = base.join(cells[path_col]);
        rows.push((cells[subject_col].to_string(), settings, trial_of(path)));
    }
    Ok(rows)
}

/// Applies one manifest option `key=value`.
fn set_option(settings: &mut Settings, option: &str) -> Result<(), String> {
    let (key, value) = option
        .split_once('=')
        .ok_or_else(|| format!("option {option:?}: expected key=value"))?;
    let bad = || format!("option {option:?}: bad value");
    match key.trim() {
        "soft_tissue" => settings.soft_tissue = value.trim().parse().map_err(|_| bad())?,
        "shape_frames" => settings.shape_frames = value.trim().parse().map_err(|_| bad())?,
        "model" => settings.model = value.trim().to_string(),
        other => {
            return Err(format!(
                "option {other:?}: expected soft_tissue, shape_frames or model"
            ))
        }
    }
    Ok(())
}
