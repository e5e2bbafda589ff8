//! The work of a batch: a subject's stage I on frames pooled from its trials, and a trial's
//! stage II from its subject's shape, each claimed, skipped when its completion record still
//! matches, and ending in either outputs plus a record or a failure record. A trial's bad input
//! fails that trial alone; only a batch that cannot write its records is an error.

use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::time::{Duration, Instant};

use bodykit_c3d::C3d;
use bodykit_smpl::export::Up;

use crate::batch::claim::Claim;
use crate::batch::files::Files;
use crate::batch::plan::{Plan, TrialId};
use crate::batch::record::{io_error, sha256_file, Failure, Headline, Record, Stamp, VERSION};
use crate::batch::shape_file::SubjectShape;
use crate::input::Input;
use crate::job::{self, GenderChoice, ViewPaths};
use crate::output::{self, npz_bytes, Assumed};
use crate::pipeline::{self, MarkerData};
use crate::prior::PosePrior;
use crate::stage1::Stage1Options;
use crate::stage2::Stage2Options;
use crate::MoshError;

/// A piece of work, given the log.
type Work<'a> = dyn FnMut(&mut dyn FnMut(&str)) -> Result<(), MoshError> + 'a;

/// How one piece of work ended.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// Done now.
    Done,
    /// Already done: its record matched.
    Skipped,
    /// Failed, with the error (recorded).
    Failed(String),
    /// Claimed by another live worker.
    Busy,
}

/// Runs a plan's work into its output folder.
pub struct Worker<'a> {
    /// The plan.
    pub plan: &'a Plan,
    /// Its output folder.
    pub files: Files,
    /// Lease of a claim (renewed every quarter of it while the work runs).
    pub lease: Duration,
}

impl Worker<'_> {
    /// The record key of subject `s`'s shape: its settings and trial files.
    fn shape_key(&self, s: usize) -> serde_json::Value {
        let subject = &self.plan.subjects[s];
        serde_json::json!({
            "settings": subject.settings,
            "trials": subject.trials.iter().map(|t| &t.c3d).collect::<Vec<_>>(),
        })
    }

    /// Whether subject `s`'s shape is done.
    pub fn shape_done(&self, s: usize) -> bool {
        self.files.shape(self.plan, s, "npz").is_file()
            && Record::load(&self.files.shape(self.plan, s, "done.json"))
                .is_some_and(|r| r.matches(&self.shape_key(s), None))
    }

    /// Whether trial `id` is done: its record matches and its subject's shape is the one it
    /// started from.
    pub fn trial_done(&self, id: TrialId) -> bool {
        let record = Record::load(&self.files.trial(self.plan, id, ".done.json"));
        let Some(record) = record else { return false };
        let shape = sha256_file(&self.files.shape(self.plan, id.0, "npz")).ok();
        self.shape_done(id.0)
            && self.files.trial(self.plan, id, "_stageii.npz").is_file()
            && self.view_paths(id).iter().flatten().all(|p| p.is_file())
            && record.matches(&self.trial_key(id), shape.as_deref())
    }

    /// Trial `id`'s GLB and PNG, where the plan asks for them.
    fn view_paths(&self, id: TrialId) -> [Option<PathBuf>; 2] {
        let views = self.plan.views;
        [
            views.glb.then(|| self.files.trial(self.plan, id, ".glb")),
            views
                .png
                .then(|| self.files.trial(self.plan, id, "_fit.png")),
        ]
    }

    /// The record key of trial `id`: its subject's settings.
    fn trial_key(&self, (s, _): TrialId) -> serde_json::Value {
        serde_json::to_value(&self.plan.subjects[s].settings).expect("settings serialise")
    }

    /// Subject `s`'s stage I, unless done or claimed.
    pub fn shape(&self, s: usize, log: &mut dyn FnMut(&str)) -> Result<Outcome, MoshError> {
        let dir = self.files.subject_dir(self.plan, s);
        std::fs::create_dir_all(&dir).map_err(|e| io_error(&dir, e))?;
        let done = self.files.shape(self.plan, s, "done.json");
        let failed = self.files.shape(self.plan, s, "failed.json");
        self.claimed(
            &self.files.shape(self.plan, s, "claim"),
            || self.shape_done(s),
            &failed,
            log,
            &mut |log| {
                let t0 = Instant::now();
                let (shape, inputs) = self.fit_subject(s, log)?;
                bodykit_io::atomic::write_bytes(
                    &self.files.shape(self.plan, s, "npz"),
                    &shape.to_npz()?,
                )?;
                Record {
                    version: VERSION.into(),
                    settings: self.shape_key(s),
                    inputs,
                    shape_sha256: None,
                    seconds: t0.elapsed().as_secs_f64(),
                    headline: None,
                }
                .save(&done)
            },
        )
    }

    /// Trial `id`'s stage II, unless done or claimed; fails when its subject has no shape.
    pub fn trial(&self, id: TrialId, log: &mut dyn FnMut(&str)) -> Result<Outcome, MoshError> {
        let failed = self.files.trial(self.plan, id, ".failed.json");
        let dir = self.files.subject_dir(self.plan, id.0);
        std::fs::create_dir_all(&dir).map_err(|e| io_error(&dir, e))?;
        self.claimed(
            &self.files.trial(self.plan, id, ".claim"),
            || self.trial_done(id),
            &failed,
            log,
            &mut |_| {
                let t0 = Instant::now();
                let shape_path = self.files.shape(self.plan, id.0, "npz");
                if !self.shape_done(id.0) {
                    let why = Failure::load(&self.files.shape(self.plan, id.0, "failed.json"))
                        .map_or("it has not run".into(), |f| f.error);
                    return Err(MoshError::Input(format!(
                        "subject {}: no shape ({why})",
                        self.plan.subjects[id.0].name
                    )));
                }
                let shape_sha = sha256_file(&shape_path)?;
                let headline = self.fit_trial(id, &shape_path)?;
                Record {
                    version: VERSION.into(),
                    settings: self.trial_key(id),
                    inputs: vec![Stamp::of(&self.plan.subjects[id.0].trials[id.1].c3d)?],
                    shape_sha256: Some(shape_sha),
                    seconds: t0.elapsed().as_secs_f64(),
                    headline: Some(headline),
                }
                .save(&self.files.trial(self.plan, id, ".done.json"))
            },
        )
    }

    /// Claims `claim`, then runs `work` unless `done`; a failure of `work` is recorded in
    /// `failed` (removed on success).
    fn claimed(
        &self,
        claim: &Path,
        done: impl Fn() -> bool,
        failed: &Path,
        log: &mut dyn FnMut(&str),
        work: &mut Work,
    ) -> Result<Outcome, MoshError> {
        if done() {
            return Ok(Outcome::Skipped);
        }
        let Some(_claim) = Claim::take(claim, self.lease)? else {
            return Ok(Outcome::Busy);
        };
        if done() {
            return Ok(Outcome::Skipped);
        }
        let t0 = Instant::now();
        match work(log) {
            Ok(()) => {
                match std::fs::remove_file(failed) {
                    Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                        return Err(io_error(failed, e))
                    }
                    _ => {}
                }
                Ok(Outcome::Done)
            }
            Err(e) => {
                let error = e.to_string();
                Failure {
                    error: error.clone(),
                    version: VERSION.into(),
                    seconds: t0.elapsed().as_secs_f64(),
                }
                .save(failed)?;
                Ok(Outcome::Failed(error))
            }
        }
    }

    /// Stage I on frames pooled from subject `s`'s readable trials whose markers agree with
    /// its first readable one's; returns the shape and the stamps of every trial file.
    fn fit_subject(
        &self,
        s: usize,
        log: &mut dyn FnMut(&str),
    ) -> Result<(SubjectShape, Vec<Stamp>), MoshError> {
        let subject = &self.plan.subjects[s];
        let settings = &subject.settings;
        let mut pooled: Option<(String, MarkerData)> = None;
        let mut stamps = Vec::new();
        for t in 0..subject.trials.len() {
            let trial = &subject.trials[t];
            if let Ok(stamp) = Stamp::of(&trial.c3d) {
                stamps.push(stamp);
            }
            let inp = match self.read_trial((s, t)) {
                Ok((inp, _, _)) => inp,
                Err(e) => {
                    log(&format!("{}: left out of stage I: {e}", trial.name));
                    continue;
                }
            };
            match &mut pooled {
                None => pooled = Some((trial.name.clone(), inp.fit)),
                Some((_, data)) if data.labels == inp.fit.labels => {
                    data.frames.extend(inp.fit.frames)
                }
                Some((first, data)) => log(&format!(
                    "{}: left out of stage I: its markers {} differ from trial {first}'s {}",
                    trial.name,
                    inp.fit.labels.join(","),
                    data.labels.join(",")
                )),
            }
        }
        let (_, data) = pooled.ok_or_else(|| {
            MoshError::Input(format!("subject {}: no trial could be read", subject.name))
        })?;
        let opts = stage1_options(settings);
        let fit = |model: &bodykit_smpl::Model| {
            let prior = PosePrior::for_joints(model.num_joints());
            pipeline::fit_shape(model, &data, &prior, &opts)
        };
        let (model, (shape, stage1_s), gender) = job::with_model(
            &settings.model,
            gender_choice(settings)?,
            fit,
            |r| &r.0.betas,
            log,
        )?;
        let model_name = match settings.model.as_str() {
            "default" => job::builtin_name(model.gender).to_string(),
            other => other.to_string(),
        };
        let shape = SubjectShape {
            shape,
            labels: data.labels,
            model: model_name,
            gender,
            stage1_s,
        };
        Ok((shape, stamps))
    }

    /// Trial `id`'s C3D file as MoSh's input, with its subject's layout (or the one inferred,
    /// and what that assumed) and held-out labels, and its frame rate.
    fn read_trial(&self, (s, t): TrialId) -> Result<(Input, Assumed, C3d), MoshError> {
        let settings = &self.plan.subjects[s].settings;
        let path = &self.plan.subjects[s].trials[t].c3d;
        let in_file = |e: MoshError| MoshError::Input(format!("{}: {e}", path.display()));
        let c3d = C3d::read(path)?;
        let frames = 0..c3d.points.n_frames;
        let markerset = settings.markerset.as_deref();
        let (inp, assumed) = job::read_input(
            &c3d.points,
            markerset,
            &settings.model,
            &settings.holdout,
            frames,
            &stage1_options(settings),
            &mut |_| {},
        )
        .map_err(in_file)?;
        Ok((inp, assumed, c3d))
    }

    /// Stage II of trial `id` from the shape in `shape_path`; writes the npz, the report and
    /// the views the plan asks for.
    fn fit_trial(&self, id: TrialId, shape_path: &Path) -> Result<Headline, MoshError> {
        let settings = &self.plan.subjects[id.0].settings;
        let c3d_path = &self.plan.subjects[id.0].trials[id.1].c3d;
        let (inp, assumed, c3d) = self.read_trial(id)?;
        let rate = c3d.points.rate;
        let (subject, model) = SubjectShape::load(shape_path)?;
        if subject.labels != inp.fit.labels {
            return Err(MoshError::Input(format!(
                "{}: its markers {} differ from those of its subject's shape {}",
                c3d_path.display(),
                inp.fit.labels.join(","),
                subject.labels.join(",")
            )));
        }
        let prior = PosePrior::for_joints(model.num_joints());
        let opts = Stage2Options {
            soft_tissue: settings.soft_tissue,
            ..Stage2Options::default()
        };
        let result = pipeline::run_from_shape(
            &model,
            &inp.fit,
            inp.heldout.as_ref(),
            &prior,
            &opts,
            subject.shape,
            subject.stage1_s,
        )?;
        let gender_name = subject.gender.split(' ').next().unwrap_or("neutral");
        let arrays = output::amass_arrays(&result, &inp.fit, gender_name, rate);
        let report = output::report(
            &result,
            &inp.fit,
            inp.heldout.as_ref(),
            inp.ignored.clone(),
            subject.gender.clone(),
        )
        .assuming(assumed);
        bodykit_io::atomic::write_bytes(
            &self.files.trial(self.plan, id, "_stageii.npz"),
            &npz_bytes(&arrays)?,
        )?;
        bodykit_io::atomic::write_bytes(
            &self.files.trial(self.plan, id, "_report.json"),
            report.to_json().as_bytes(),
        )?;
        let [glb, png] = self.view_paths(id);
        let views = ViewPaths {
            up: Up::Auto,
            glb: glb.as_deref(),
            png: png.as_deref(),
        };
        job::write_views(&c3d, &inp, &model, &result, &views, &mut |_| {})?;
        Ok(Headline {
            frames: inp.fit.num_frames(),
            observed_error_cm: report.observed_error_cm,
            heldout_error_cm: report.heldout_error_cm,
            gender: report.gender,
        })
    }
}

/// Stage I's options under `settings`: its frame count and seed.
fn stage1_options(settings: &crate::batch::plan::Settings) -> Stage1Options {
    Stage1Options {
        num_frames: settings.shape_frames,
        seed: settings.seed,
        ..Stage1Options::default()
    }
}

/// The gender setting of `settings`.
fn gender_choice(settings: &crate::batch::plan::Settings) -> Result<GenderChoice, MoshError> {
    GenderChoice::from_str(&settings.gender).map_err(MoshError::Input)
}
