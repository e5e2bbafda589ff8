//! Claims, so that workers sharing an output folder never run one trial twice at a time: a
//! claim file is created exclusively (`O_EXCL`, atomic on local and NFSv3+ filesystems) and
//! holds its owner and the end of its lease. The owner renews the lease every quarter of it
//! while it works; a claim whose lease ran out (its worker was killed), or whose owner process
//! on this host is gone, is taken over: renamed aside (only one taker's rename succeeds),
//! checked to be the stale one, then created anew.

use std::fs::OpenOptions;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{self, RecvTimeoutError};
use std::thread::JoinHandle;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use serde::{Deserialize, Serialize};

use crate::batch::record::io_error;
use crate::MoshError;

/// A claim file's contents.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Lease {
    /// `host:pid:n`, unique per claim.
    pub owner: String,
    /// Host of the owner.
    pub host: String,
    /// Process id of the owner.
    pub pid: u32,
    /// Seconds since the epoch at which the claim may be taken over.
    pub expires: f64,
}

impl Lease {
    /// Whether the claim may be taken over now.
    pub fn stale(&self) -> bool {
        self.expires < now() || (self.host == host() && !process_alive(self.pid))
    }

    /// Reads a claim file; `None` when it is missing or half-written.
    pub fn load(path: &Path) -> Option<Lease> {
        serde_json::from_slice(&std::fs::read(path).ok()?).ok()
    }
}

/// A held claim: renewed in the background, removed when dropped.
pub struct Claim {
    path: PathBuf,
    stop: Option<mpsc::Sender<()>>,
    renewer: Option<JoinHandle<()>>,
}

impl Claim {
    /// Claims `path` for `lease`, or returns `None` when a live claim holds it.
    pub fn take(path: &Path, lease: Duration) -> Result<Option<Claim>, MoshError> {
        let mine = new_lease(lease);
        if !create(path, &mine)? {
            let Some(held) = Lease::load(path) else {
                // Being written this instant, or unreadable: treat as held until it expires.
                return Ok(None);
            };
            if !held.stale() || !take_over(path, &held)? || !create(path, &mine)? {
                return Ok(None);
            }
        }
        let (stop, stopped) = mpsc::channel::<()>();
        let (renew_path, owner) = (path.to_path_buf(), mine.owner.clone());
        let renewer = std::thread::spawn(move || {
            while let Err(RecvTimeoutError::Timeout) = stopped.recv_timeout(lease / 4) {
                let mut renewed = new_lease(lease);
                renewed.owner = owner.clone();
                let json = serde_json::to_vec(&renewed).expect("lease serialises");
                let _ = bodykit_io::atomic::write_bytes(&renew_path, &json);
            }
        });
        Ok(Some(Claim {
            path: path.to_path_buf(),
            stop: Some(stop),
            renewer: Some(renewer),
        }))
    }
}

impl Drop for Claim {
    fn drop(&mut self) {
        drop(self.stop.take());
        if let Some(r) = self.renewer.take() {
            let _ = r.join();
        }
        let _ = std::fs::remove_file(&self.path);
    }
}

/// Creates the claim file exclusively; `false` if it exists.
fn create(path: &Path, lease: &Lease) -> Result<bool, MoshError> {
    match OpenOptions::new().write(true).create_new(true).open(path) {
        Ok(mut f) => {
            let json = serde_json::to_vec(lease).expect("lease serialises");
            f.write_all(&json)
                .and_then(|()| f.sync_all())
                .map_err(|e| io_error(path, e))?;
            Ok(true)
        }
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => Ok(false),
        Err(e) => Err(io_error(path, e)),
    }
}

/// Moves the stale claim `held` out of the way; `false` if another worker was quicker (its
/// fresh claim, if that is what was moved, is put back).
fn take_over(path: &Path, held: &Lease) -> Result<bool, MoshError> {
    let aside = path.with_extension(format!(
        "stale.{}",
        new_lease(Duration::ZERO).owner.replace(':', "-")
    ));
    if std::fs::rename(path, &aside).is_err() {
        return Ok(false);
    }
    let moved = Lease::load(&aside);
    let ours = moved.as_ref().is_some_and(|m| m.owner == held.owner);
    if !ours {
        // Someone's fresh claim: restore it unless yet another claim appeared meanwhile.
        let _ = std::fs::hard_link(&aside, path);
    }
    std::fs::remove_file(&aside).map_err(|e| io_error(&aside, e))?;
    Ok(ours)
}

/// A lease for this process ending `lease` from now.
fn new_lease(lease: Duration) -> Lease {
    static COUNT: AtomicU64 = AtomicU64::new(0);
    let (host, pid) = (host(), std::process::id());
    Lease {
        owner: format!("{host}:{pid}:{}", COUNT.fetch_add(1, Ordering::Relaxed)),
        host,
        pid,
        expires: now() + lease.as_secs_f64(),
    }
}

/// Seconds since the epoch.
fn now() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

/// This machine's host name (Linux), else `localhost`.
fn host() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|h| h.trim().to_string())
        .unwrap_or_else(|_| "localhost".into())
}

/// Whether process `pid` of this host runs; assumed so where `/proc` is absent.
fn process_alive(pid: u32) -> bool {
    !Path::new("/proc/self").exists() || Path::new(&format!("/proc/{pid}")).exists()
}
