//! `bodykit batch`'s library on a small synthetic archive: per-subject stage I pooled across
//! trials, completion records (skip what is done, redo what changed), failures kept to their
//! trial, claims with leases, the plan's checks and the index.

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering::SeqCst};
use std::time::Duration;

use bodykit_mosh::batch::claim::{Claim, Lease};
use bodykit_mosh::batch::files::Files;
use bodykit_mosh::batch::index::{Index, Status};
use bodykit_mosh::batch::plan::{Plan, Settings, Views};
use bodykit_mosh::batch::run::run_local;
use bodykit_mosh::batch::shape_file::SubjectShape;
use bodykit_mosh::batch::synthetic::write_archive;
use bodykit_mosh::batch::work::{Outcome, Worker};

const FRAMES: usize = 12;

fn settings() -> Settings {
    Settings {
        model: "default".into(),
        gender: "neutral".into(),
        markerset: None,
        holdout: vec![],
        shape_frames: 6,
        seed: 0,
        soft_tissue: false,
    }
}

fn worker<'a>(plan: &'a Plan, out: &Path) -> Worker<'a> {
    Worker {
        plan,
        files: Files::new(out),
        lease: Duration::from_secs(60),
    }
}

fn quiet(_: &str, _: &str) {}

#[test]
fn a_run_pools_stage_one_keeps_failures_to_their_trial_and_redoes_only_what_changed() {
    let dir = tempfile::tempdir().unwrap();
    let (input, out) = (dir.path().join("in"), dir.path().join("out"));
    write_archive(&input, 2, 2, FRAMES).unwrap();
    let s1 = input.join("synthetic/subject01");
    std::fs::write(s1.join("trial03.c3d"), b"not a c3d file").unwrap();
    // A trial whose labels disagree with its subject's: one marker renamed.
    let mut odd = bodykit_c3d::C3d::read(s1.join("trial02.c3d"))
        .unwrap()
        .points;
    odd.labels[0] = "NOTAMARKER".into();
    bodykit_c3d::write(&s1.join("trial04.c3d"), &odd, &Default::default()).unwrap();

    let plan = Plan::read(&input, &settings()).unwrap();
    assert_eq!(plan.subjects.len(), 2);
    assert_eq!(plan.num_trials(), 6);
    let w = worker(&plan, &out);
    // Interrupted (as Ctrl-C does) after the first trial: the trial in flight finishes,
    // nothing new starts, and the next run goes on from there.
    let stop = AtomicBool::new(false);
    let first = run_local(&w, 1, &quiet, &|c| stop.store(c.left() < 6, SeqCst), &stop).unwrap();
    assert_eq!(
        (first.done + first.failed, first.left()),
        (1, 5),
        "{first:?}"
    );
    let counts = run_local(&w, 2, &quiet, &|_| {}, &AtomicBool::new(false)).unwrap();
    assert_eq!((counts.done, counts.failed), (4, 2), "{counts:?}");

    let index = Index::read(&w);
    let status = |name: &str| {
        index
            .trials
            .iter()
            .find(|e| e.trial.ends_with(name))
            .unwrap()
            .clone()
    };
    let corrupt = status("subject01/trial03");
    assert_eq!(corrupt.status, Status::Failed);
    assert!(
        corrupt.error.as_deref().unwrap().contains("trial03.c3d"),
        "{corrupt:?}"
    );
    let odd = status("subject01/trial04");
    assert_eq!(odd.status, Status::Failed);
    let error = odd.error.unwrap();
    assert!(
        error.contains("trial04.c3d") && error.contains("differ"),
        "{error}"
    );
    assert_eq!(index.done, 4);
    let done = status("subject02/trial01");
    assert_eq!(done.frames, Some(FRAMES));
    assert!(done.observed_error_cm.unwrap() < 2.0, "{done:?}");

    // Stage I drew its frames across both readable, agreeing trials of subject01.
    let (shape, _) = SubjectShape::load(&w.files.shape(&plan, 0, "npz")).unwrap();
    assert_eq!(shape.shape.frames.len(), 6);
    assert!(
        shape.shape.frames.iter().any(|&t| t < FRAMES),
        "{:?}",
        shape.shape.frames
    );
    assert!(
        shape.shape.frames.iter().any(|&t| t >= FRAMES),
        "{:?}",
        shape.shape.frames
    );

    // Done work is skipped; failures are retried.
    assert_eq!(w.trial((1, 0), &mut |_| {}).unwrap(), Outcome::Skipped);
    assert!(matches!(
        w.trial((0, 2), &mut |_| {}).unwrap(),
        Outcome::Failed(_)
    ));

    // Views asked for later refit only the trials that lack them, never a stage I; the GLB
    // loads as glTF with the trial's frames, the PNG decodes.
    let mut viewed = plan.clone();
    viewed.views = Views {
        glb: true,
        png: true,
    };
    let wv = worker(&viewed, &out);
    assert!(wv.shape_done(1) && !wv.trial_done((1, 0)));
    assert_eq!(wv.trial((1, 0), &mut |_| {}).unwrap(), Outcome::Done);
    assert!(wv.trial_done((1, 0)) && wv.shape_done(1));
    let (doc, buffers, _) = gltf::import(w.files.trial(&plan, (1, 0), ".glb")).unwrap();
    let anim = doc.animations().next().expect("an animation");
    let times = anim.channels().next().unwrap().sampler().input();
    assert_eq!(times.count(), FRAMES);
    assert!(!buffers.is_empty());
    let png = image::open(w.files.trial(&plan, (1, 0), "_fit.png")).unwrap();
    assert!(png.width() > 100 && png.height() > 100);

    // A changed input redoes its subject's shape and so every trial of that subject, only.
    let s2 = input.join("synthetic/subject02");
    std::fs::copy(s2.join("trial02.c3d"), s2.join("trial01.c3d")).unwrap();
    assert!(!w.shape_done(1) && !w.trial_done((1, 0)) && !w.trial_done((1, 1)));
    assert!(w.shape_done(0) && w.trial_done((0, 0)));
    // Other settings redo everything.
    let mut other = settings();
    other.seed = 1;
    let replanned = Plan::read(&input, &other).unwrap();
    assert!(!worker(&replanned, &out).shape_done(0));
}

#[test]
fn a_claim_is_exclusive_until_released_or_stale() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("t.claim");
    let claim = Claim::take(&path, Duration::from_secs(60))
        .unwrap()
        .expect("free");
    assert!(
        Claim::take(&path, Duration::from_secs(60))
            .unwrap()
            .is_none(),
        "held"
    );
    drop(claim);
    assert!(!path.exists(), "released");

    // A lease that ran out, or a dead owner on this host, is taken over.
    let lease = |pid: u32, expires: f64| Lease {
        owner: format!("h:{pid}:0"),
        host: std::fs::read_to_string("/proc/sys/kernel/hostname")
            .unwrap()
            .trim()
            .into(),
        pid,
        expires,
    };
    let far = 4.0e9;
    let write = |l: &Lease| std::fs::write(&path, serde_json::to_vec(l).unwrap()).unwrap();
    write(&lease(std::process::id(), 1.0));
    assert!(
        Claim::take(&path, Duration::from_secs(60))
            .unwrap()
            .is_some(),
        "expired lease"
    );
    write(&lease(u32::MAX - 1, far));
    assert!(
        Claim::take(&path, Duration::from_secs(60))
            .unwrap()
            .is_some(),
        "dead owner"
    );
    write(&lease(std::process::id(), far));
    assert!(
        Claim::take(&path, Duration::from_secs(60))
            .unwrap()
            .is_none(),
        "live owner"
    );
}

#[test]
fn a_manifest_sets_per_subject_options_and_names_a_disagreeing_trial() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("m.csv");
    std::fs::write(
        &csv,
        "path,subject,gender,holdout,options\n\
                          a.c3d,s1,female,LFHD;RFHD,shape_frames=20\n\
                          b.c3d,s1,female,LFHD;RFHD,shape_frames=20\n\
                          c.c3d,s2,,,\n",
    )
    .unwrap();
    let plan = Plan::read(&csv, &settings()).unwrap();
    let s1 = &plan.subjects[0].settings;
    assert_eq!((s1.gender.as_str(), s1.shape_frames), ("female", 20));
    assert_eq!(s1.holdout, ["LFHD", "RFHD"]);
    assert_eq!(plan.subjects[1].settings, settings());
    assert_eq!(plan.subjects[0].trials[1].c3d, dir.path().join("b.c3d"));

    std::fs::write(
        &csv,
        "path,subject,gender\na.c3d,s1,female\nb.c3d,s1,male\n",
    )
    .unwrap();
    let error = Plan::read(&csv, &settings()).unwrap_err().to_string();
    assert!(
        error.contains("b.c3d") && error.contains("a.c3d"),
        "{error}"
    );
    std::fs::write(&csv, "path,subject,gender\na.c3d,s1,woman\n").unwrap();
    let error = Plan::read(&csv, &settings()).unwrap_err().to_string();
    assert!(
        error.contains("a.c3d") && error.contains("woman"),
        "{error}"
    );
    std::fs::write(&csv, "path,subject,speed\na.c3d,s1,1\n").unwrap();
    let error = Plan::read(&csv, &settings()).unwrap_err().to_string();
    assert!(
        error.contains("m.csv:1") && error.contains("speed"),
        "{error}"
    );
}
