//! `bodykit batch submit --slurm` on a real one-node Slurm started on localhost: 12 synthetic
//! trials of 3 subjects, one stage-II array task cancelled mid-run, the rest resubmitted, and
//! every output equal to a single-process `bodykit batch run` of the same plan.
//!
//! The daemons (munged, slurmctld, slurmd) run from a temporary folder with a generated key and
//! `slurm.conf` (no cgroups: proctrack/linuxproc, task/none, no accounting) and are stopped by
//! a guard, also when the test fails. Every wait is bounded and says what it waited for.

use std::collections::HashMap;
use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use bodykit_io::array::Field;

const BIN: &str = env!("CARGO_BIN_EXE_bodykit");
/// Options of every batch command: few frames, so a trial takes about a second.
const OPTS: [&str; 4] = ["--gender", "neutral", "--shape-frames", "3"];
/// The same thread count for every process, so that stage II's chunks (one per thread) agree.
const THREADS: &str = "2";

/// A one-node Slurm cluster in a temporary folder.
struct Cluster {
    dir: tempfile::TempDir,
    daemons: Vec<(&'static str, Child)>,
}

impl Cluster {
    fn start() -> Cluster {
        for program in [
            "munged",
            "slurmctld",
            "slurmd",
            "sbatch",
            "squeue",
            "scancel",
        ] {
            let found = ["/usr/sbin", "/usr/bin", "/sbin", "/bin"]
                .iter()
                .any(|d| Path::new(d).join(program).exists());
            assert!(
                found,
                "{program} not found: run scripts/deps (it installs Debian's slurm-wlm and munge)"
            );
        }
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let munge = d.join("munge");
        for sub in ["state", "spool", "munge"] {
            std::fs::create_dir(d.join(sub)).unwrap();
        }
        let key: Vec<u8> = (0..1024u32)
            .map(|i| (i.wrapping_mul(2654435761) >> 13) as u8)
            .collect();
        std::fs::write(munge.join("key"), key).unwrap();
        set_mode(&munge.join("key"), 0o400);
        set_mode(&munge, 0o755);
        // The daemons run as the user running the test (root in CI, where scripts/deps runs).
        let user = Command::new("id").arg("-un").output().unwrap();
        let user = String::from_utf8_lossy(&user.stdout).trim().to_string();
        let host = std::fs::read_to_string("/proc/sys/kernel/hostname")
            .unwrap()
            .trim()
            .to_string();
        let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
        let conf = format!(
            "ClusterName=bodykittest\nSlurmctldHost={host}(127.0.0.1)\nSlurmUser={user}\nSlurmdUser={user}\n\
             AuthType=auth/munge\nAuthInfo=socket={sock}\nCredType=cred/munge\n\
             SlurmctldPort={p1}\nSlurmdPort={p2}\nStateSaveLocation={d}/state\nSlurmdSpoolDir={d}/spool\n\
             SlurmctldPidFile={d}/slurmctld.pid\nSlurmdPidFile={d}/slurmd.pid\n\
             SlurmctldLogFile={d}/slurmctld.log\nSlurmdLogFile={d}/slurmd.log\n\
             ProctrackType=proctrack/linuxproc\nTaskPlugin=task/none\nJobAcctGatherType=jobacct_gather/none\n\
             AccountingStorageType=accounting_storage/none\nJobCompType=jobcomp/none\nMpiDefault=none\n\
             SchedulerType=sched/backfill\nSelectType=select/cons_tres\nSelectTypeParameters=CR_Core\n\
             ReturnToService=2\nSlurmdParameters=config_overrides\n\
             NodeName=bk0 NodeAddr=127.0.0.1 CPUs={cpus} State=UNKNOWN\n\
             PartitionName=debug Nodes=bk0 Default=YES MaxTime=INFINITE State=UP\n",
            sock = munge.join("sock").display(),
            p1 = free_port(),
            p2 = free_port(),
            d = d.display(),
        );
        std::fs::write(d.join("slurm.conf"), conf).unwrap();
        let mut cluster = Cluster {
            dir,
            daemons: Vec::new(),
        };
        let m = |f: &str| munge.join(f).display().to_string();
        cluster.spawn(
            "munged",
            &[
                "-F",
                "-f",
                &format!("--socket={}", m("sock")),
                &format!("--key-file={}", m("key")),
                &format!("--log-file={}", m("log")),
                &format!("--pid-file={}", m("pid")),
                &format!("--seed-file={}", m("seed")),
            ],
        );
        cluster.wait("munged's socket", 30, |c| {
            c.dir.path().join("munge/sock").exists()
        });
        let conf = cluster.conf().display().to_string();
        cluster.spawn("slurmctld", &["-D", "-f", &conf]);
        cluster.spawn("slurmd", &["-D", "-f", &conf, "-N", "bk0"]);
        cluster.wait("the node to be idle (sinfo)", 60, |c| {
            let out = c.slurm("sinfo", &["--noheader", "--format=%T"]);
            String::from_utf8_lossy(&out.stdout).trim() == "idle"
        });
        cluster
    }

    fn conf(&self) -> PathBuf {
        self.dir.path().join("slurm.conf")
    }

    fn spawn(&mut self, name: &'static str, args: &[&str]) {
        let log = std::fs::File::create(self.dir.path().join(format!("{name}.out"))).unwrap();
        let child = Command::new(name)
            .args(args)
            .env("SLURM_CONF", self.conf())
            .stdout(log.try_clone().unwrap())
            .stderr(log)
            .spawn()
            .unwrap_or_else(|e| panic!("starting {name}: {e} (run scripts/deps)"));
        self.daemons.push((name, child));
    }

    /// A Slurm client command against this cluster.
    fn slurm(&self, program: &str, args: &[&str]) -> Output {
        Command::new(program)
            .args(args)
            .env("SLURM_CONF", self.conf())
            .output()
            .unwrap()
    }

    /// bodykit with this cluster's `SLURM_CONF`.
    fn bodykit(&self, args: &[&str]) -> Output {
        Command::new(BIN)
            .args(args)
            .env("SLURM_CONF", self.conf())
            .env("RAYON_NUM_THREADS", THREADS)
            .stdin(Stdio::null())
            .output()
            .unwrap()
    }

    /// Queued or running jobs as `id state` lines.
    fn queue(&self) -> Vec<String> {
        let out = self.slurm("squeue", &["--noheader", "--format=%i %T"]);
        String::from_utf8_lossy(&out.stdout)
            .lines()
            .map(str::to_string)
            .collect()
    }

    /// Polls `cond` every 200 ms for at most `secs` seconds; panics naming `what` and showing
    /// the daemons' logs when it never holds.
    fn wait(&self, what: &str, secs: u64, mut cond: impl FnMut(&Cluster) -> bool) {
        let start = Instant::now();
        while !cond(self) {
            if start.elapsed() > Duration::from_secs(secs) {
                panic!("waited {secs} s for {what}; logs:\n{}", self.logs());
            }
            std::thread::sleep(Duration::from_millis(200));
        }
    }

    fn logs(&self) -> String {
        let tail = |p: PathBuf| {
            let text = std::fs::read_to_string(&p).unwrap_or_default();
            let lines: Vec<&str> = text.lines().collect();
            format!(
                "== {}\n{}",
                p.display(),
                lines[lines.len().saturating_sub(15)..].join("\n")
            )
        };
        ["munged.out", "slurmctld.log", "slurmd.log"]
            .iter()
            .map(|f| tail(self.dir.path().join(f)))
            .collect::<Vec<_>>()
            .join("\n")
    }
}

impl Drop for Cluster {
    /// Cancels every job, waits (bounded) for the queue to empty, then stops the daemons:
    /// SIGTERM, and SIGKILL for any still running 10 s later.
    fn drop(&mut self) {
        let _ = self.slurm("scancel", &["--partition=debug"]);
        let start = Instant::now();
        while !self.queue().is_empty() && start.elapsed() < Duration::from_secs(30) {
            std::thread::sleep(Duration::from_millis(200));
        }
        for (_, child) in self.daemons.iter_mut().rev() {
            // SAFETY: signalling a child this process started and has not yet reaped.
            unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
            let start = Instant::now();
            while child.try_wait().ok().flatten().is_none() {
                if start.elapsed() > Duration::from_secs(10) {
                    let _ = child.kill();
                    let _ = child.wait();
                    break;
                }
                std::thread::sleep(Duration::from_millis(100));
            }
        }
    }
}

fn set_mode(path: &Path, mode: u32) {
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(path, std::fs::Permissions::from_mode(mode)).unwrap();
}

fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

fn ok(out: Output, what: &str) -> String {
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.status.success(), "{what} failed:\n{text}");
    text
}

/// An npz member: shape and float bits, or strings.
type Contents = (Vec<usize>, Vec<u64>, Vec<String>);

/// Every array of an npz, floats as bits (so NaN where a marker is missing compares equal).
fn arrays(path: &Path) -> HashMap<String, Contents> {
    let fields =
        bodykit_io::npz::read_npz(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    fields
        .into_iter()
        .map(|(k, f)| {
            let v = match f {
                Field::Array(a) => (
                    a.shape,
                    a.data.iter().map(|x| x.to_bits()).collect(),
                    vec![],
                ),
                Field::Text(t) => (vec![], vec![], t),
                Field::Sparse(_) => panic!("{}: sparse `{k}`", path.display()),
            };
            (k, v)
        })
        .collect()
}

/// The `.npz` files under `root`, relative to it, sorted, outside `slurm/`.
fn npz_files(root: &Path) -> Vec<PathBuf> {
    let mut found: Vec<PathBuf> = (walk(root).into_iter())
        .filter(|p| p.extension() == Some("npz".as_ref()))
        .map(|p| p.strip_prefix(root).unwrap().to_path_buf())
        .filter(|p| !p.starts_with("slurm"))
        .collect();
    found.sort();
    found
}

#[test]
fn slurm_arrays_survive_a_cancelled_task_and_match_a_local_run() {
    let cluster = Cluster::start();
    let tmp = cluster.dir.path();
    let (input, reference, out) = (tmp.join("in"), tmp.join("ref"), tmp.join("out"));
    let s = |p: &Path| p.display().to_string();
    ok(
        cluster.bodykit(&[
            "batch",
            "synthetic",
            &s(&input),
            "--subjects",
            "3",
            "--trials",
            "4",
            "--frames",
            "24",
        ]),
        "batch synthetic",
    );
    let with_opts = |args: &[&str]| -> Vec<String> {
        args.iter()
            .chain(OPTS.iter())
            .map(|a| a.to_string())
            .collect()
    };
    let run = with_opts(&[
        "batch",
        "run",
        &s(&input),
        "-o",
        &s(&reference),
        "--jobs",
        "1",
    ]);
    ok(
        cluster.bodykit(&run.iter().map(String::as_str).collect::<Vec<_>>()),
        "batch run",
    );

    let submit = with_opts(&[
        "batch",
        "submit",
        &s(&input),
        "-o",
        &s(&out),
        "--slurm",
        "--max-tasks",
        "6",
    ]);
    let submit: Vec<&str> = submit.iter().map(String::as_str).collect();
    let status_args = with_opts(&["batch", "status", &s(&input), "-o", &s(&out)]);
    let status_args: Vec<&str> = status_args.iter().map(String::as_str).collect();
    let batch_status = || ok(cluster.bodykit(&status_args), "batch status");
    let first = ok(cluster.bodykit(&submit), "first batch submit");
    assert!(
        first.contains("submitted 3 subjects") && first.contains("12 trials"),
        "{first}"
    );

    // Cancel a stage-II task while it is in the middle of its first of two trials.
    let mut cancelled = String::new();
    cluster.wait("a stage-II task fitting a trial", 240, |c| {
        let claimed = npz_files(&out).len() < 15
            && std::fs::read_dir(out.join("synthetic"))
                .into_iter()
                .flatten()
                .flatten()
                .any(|d| {
                    std::fs::read_dir(d.path())
                        .into_iter()
                        .flatten()
                        .flatten()
                        .any(|f| {
                            f.path().extension() == Some("claim".as_ref())
                                && !f.path().ends_with("shape.claim")
                        })
                });
        let running = c
            .queue()
            .into_iter()
            .find(|l| l.ends_with("RUNNING") && l.contains('_'));
        match (claimed, running) {
            (true, Some(line)) if line.split('_').next() == Some(&trials_job(&out)) => {
                cancelled = line.split(' ').next().unwrap().to_string();
                true
            }
            _ => false,
        }
    });
    ok(cluster.slurm("scancel", &[&cancelled]), "scancel");
    cluster.wait("the first submission to finish", 300, |c| {
        c.queue().is_empty()
    });
    let status = batch_status();
    assert!(
        !status.starts_with("12 done"),
        "cancelling {cancelled} lost nothing:\n{status}"
    );

    let second = ok(cluster.bodykit(&submit), "second batch submit");
    assert!(
        second.contains("submitted 0 subjects"),
        "stage I is not redone: {second}"
    );
    cluster.wait("the resubmission to finish", 300, |c| c.queue().is_empty());
    let status = batch_status();
    assert!(
        status.starts_with("12 done, 0 running, 0 failed, 0 pending"),
        "{status}"
    );

    let files = npz_files(&reference);
    assert_eq!(files.len(), 15, "3 shapes and 12 trials: {files:?}");
    assert_eq!(npz_files(&out), files);
    for f in &files {
        let (mut a, mut b) = (arrays(&reference.join(f)), arrays(&out.join(f)));
        // Stage I's seconds, a timing, are the one member that may differ.
        a.remove("stage1_s");
        b.remove("stage1_s");
        assert_eq!(
            a,
            b,
            "{} differs between the local run and Slurm",
            f.display()
        );
    }
    let leftovers: Vec<PathBuf> = walk(&out)
        .into_iter()
        .filter(|p| {
            let name = p.file_name().unwrap().to_string_lossy();
            name.ends_with(".claim") || name.ends_with(".tmp") || name.contains(".stale.")
        })
        .collect();
    assert!(leftovers.is_empty(), "files left behind: {leftovers:?}");
}

/// The stage-II job id of the latest submission to `out`.
fn trials_job(out: &Path) -> String {
    let mut dirs: Vec<u32> = std::fs::read_dir(out.join("slurm"))
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| e.file_name().to_str()?.parse().ok())
        .collect();
    dirs.sort();
    let Some(last) = dirs.last() else {
        return String::new();
    };
    let json = std::fs::read(out.join("slurm").join(last.to_string()).join("jobs.json"))
        .unwrap_or_default();
    let v: serde_json::Value = serde_json::from_slice(&json).unwrap_or_default();
    v["trials_job"].as_str().unwrap_or("").to_string()
}

/// Every file under `root`.
fn walk(root: &Path) -> Vec<PathBuf> {
    let mut found = Vec::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p)
            } else {
                found.push(p)
            }
        }
    }
    found
}
