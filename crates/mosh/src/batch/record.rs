//! Completion and failure records. A subject's shape or a trial is done only when its record
//! exists and still matches: the same bodykit version, settings and inputs (each input's size,
//! modification time and SHA-256; a file whose size or time changed is hashed again), and for
//! a trial the same shape. Anything else is redone; a failure record keeps the error for the
//! index and is replaced by the next attempt.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::time::UNIX_EPOCH;

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::MoshError;

/// The bodykit version records are written by.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// An input file as a record saw it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Stamp {
    /// The file.
    pub path: PathBuf,
    /// Its size in bytes.
    pub size: u64,
    /// Its modification time, nanoseconds since the epoch.
    pub mtime_ns: u128,
    /// SHA-256 of its bytes, hex.
    pub sha256: String,
}

impl Stamp {
    /// Reads and hashes `path`.
    pub fn of(path: &Path) -> Result<Stamp, MoshError> {
        let (size, mtime_ns) = size_and_time(path)?;
        Ok(Stamp {
            path: path.to_path_buf(),
            size,
            mtime_ns,
            sha256: sha256_file(path)?,
        })
    }

    /// Whether the file is unchanged: same size and time, or else the same bytes.
    pub fn still_matches(&self) -> bool {
        match size_and_time(&self.path) {
            Ok((size, time)) if size == self.size && time == self.mtime_ns => true,
            Ok((size, _)) if size == self.size => {
                sha256_file(&self.path).is_ok_and(|h| h == self.sha256)
            }
            _ => false,
        }
    }
}

/// A file's size and modification time.
fn size_and_time(path: &Path) -> Result<(u64, u128), MoshError> {
    let meta = std::fs::metadata(path).map_err(|source| io_error(path, source))?;
    let time = meta
        .modified()
        .ok()
        .and_then(|t| t.duration_since(UNIX_EPOCH).ok())
        .map_or(0, |d| d.as_nanos());
    Ok((meta.len(), time))
}

/// SHA-256 of a file's bytes, hex.
pub fn sha256_file(path: &Path) -> Result<String, MoshError> {
    let mut file = std::fs::File::open(path).map_err(|source| io_error(path, source))?;
    let mut hasher = Sha256::new();
    let mut buf = vec![0u8; 1 << 16];
    loop {
        let n = file
            .read(&mut buf)
            .map_err(|source| io_error(path, source))?;
        if n == 0 {
            break;
        }
        hasher.update(&buf[..n]);
    }
    Ok(hex(&hasher.finalize()))
}

/// SHA-256 of bytes, hex.
pub fn sha256(bytes: &[u8]) -> String {
    hex(&Sha256::digest(bytes))
}

/// Lower-case hex.
fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// The report's headline numbers, kept in a trial's record for the index.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Headline {
    /// Frames in the trial.
    pub frames: usize,
    /// Mean observed marker error (cm).
    pub observed_error_cm: f64,
    /// Mean held-out marker error (cm), if markers were held out.
    pub heldout_error_cm: Option<f64>,
    /// Gender the fit used.
    pub gender: String,
}

/// What a finished shape or trial was made from, and what it cost.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Record {
    /// bodykit version.
    pub version: String,
    /// The settings, as the plan holds them (JSON).
    pub settings: serde_json::Value,
    /// The inputs: a subject's usable C3D files, or a trial's C3D file.
    pub inputs: Vec<Stamp>,
    /// SHA-256 of the shape a trial started from (`None` for a shape).
    pub shape_sha256: Option<String>,
    /// Seconds the work took.
    pub seconds: f64,
    /// A trial's headline numbers.
    pub headline: Option<Headline>,
}

impl Record {
    /// Whether this record still describes `settings`, unchanged inputs and (for a trial) the
    /// shape of hash `shape`.
    pub fn matches(&self, settings: &serde_json::Value, shape: Option<&str>) -> bool {
        self.version == VERSION
            && &self.settings == settings
            && self.shape_sha256.as_deref() == shape
            && self.inputs.iter().all(Stamp::still_matches)
    }

    /// Reads a record; `None` when missing or unreadable (then the work is redone).
    pub fn load(path: &Path) -> Option<Record> {
        serde_json::from_slice(&std::fs::read(path).ok()?).ok()
    }

    /// Writes the record atomically.
    pub fn save(&self, path: &Path) -> Result<(), MoshError> {
        let json = serde_json::to_string_pretty(self).expect("record serialises") + "\n";
        Ok(bodykit_io::atomic::write_bytes(path, json.as_bytes())?)
    }
}

/// Why a shape or trial failed.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Failure {
    /// The error, as printed.
    pub error: String,
    /// bodykit version.
    pub version: String,
    /// Seconds until it failed.
    pub seconds: f64,
}

impl Failure {
    /// Reads a failure record, if there is one.
    pub fn load(path: &Path) -> Option<Failure> {
        serde_json::from_slice(&std::fs::read(path).ok()?).ok()
    }

    /// Writes it atomically.
    pub fn save(&self, path: &Path) -> Result<(), MoshError> {
        let json = serde_json::to_string_pretty(self).expect("failure serialises") + "\n";
        Ok(bodykit_io::atomic::write_bytes(path, json.as_bytes())?)
    }
}

/// A MoSh error for file `path`.
pub fn io_error(path: &Path, source: std::io::Error) -> MoshError {
    MoshError::Io {
        path: path.display().to_string(),
        source,
    }
}
