//! Whole mocap archives (`bodykit batch`): one shape per subject from frames pooled across its
//! trials (stage I, `<subject>/shape.npz`), then each trial's stage II from it, resumable and
//! safe to share among workers.
//!
//! - `plan.rs`: [`plan::Plan`], subjects and trials from a folder tree or a manifest CSV.
//! - `files.rs`: [`files::Files`], where every output and record goes.
//! - `record.rs`: completion records (inputs' hashes, settings, version) and failure records.
//! - `claim.rs`: [`claim::Claim`], exclusive claim files with renewed leases.
//! - `shape_file.rs`: [`shape_file::SubjectShape`], a subject's stage I on disk.
//! - `work.rs`: [`work::Worker`], a subject's stage I and a trial's stage II.
//! - `run.rs`: [`run::run_local`] with N workers, [`run::run_task`] for a Slurm array task.
//! - `index.rs`: [`index::Index`], every trial's status, as `batch.json` and `batch.csv`.
//! - `contact_sheet.rs`: one thumbnail per trial, `contact_sheet.png`.
//! - `slurm.rs`: sbatch scripts and their submission, `squeue`/`sacct` read back.
//! - `synthetic.rs`: synthetic archives of known subjects, for tests and benchmarks.

pub mod claim;
pub mod contact_sheet;
pub mod files;
pub mod index;
pub mod plan;
pub mod record;
pub mod run;
pub mod shape_file;
pub mod slurm;
pub mod synthetic;
pub mod work;
