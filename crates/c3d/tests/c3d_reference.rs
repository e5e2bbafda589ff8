//! Every real C3D file in `testdata/mocap/` read as ezc3d 1.7.2 reads it
//! (`reference_ezc3d.json`): labels, rate, frame range, units, invalid fraction, and every
//! point's coordinates in metres (or missing) at the first, middle and last frame.
//!
//! ezc3d misreads one file: c3dorg_Sample28_dynamic.C3D stores 6 analog words per frame
//! (header word 3; the file size is exactly that), but its ANALOG group has no RATE, and ezc3d
//! then skips no analog words, so from frame 1 on its points are shifted (residuals like
//! -1245.2, markers jumping ~0.7 m per frame). For such files the samples after frame 0 and the
//! invalid fraction are checked against a second reader, the `c3d` package
//! (`c3d_reference_pyc3d.json`, made by `c3d_reference_pyc3d.py`), and against smooth motion.

use std::path::PathBuf;

use bodykit_c3d::C3d;
use bodykit_testdata::test_data;
use serde_json::Value;

fn mocap_dir() -> PathBuf {
    test_data("mocap")
}

fn reference() -> Vec<Value> {
    let text = std::fs::read_to_string(mocap_dir().join("reference_ezc3d.json")).unwrap();
    serde_json::from_str::<Value>(&text)
        .unwrap()
        .as_array()
        .unwrap()
        .clone()
}

/// The second reader's values for the files ezc3d misreads.
fn pyc3d_reference() -> Vec<Value> {
    let text = include_str!("c3d_reference_pyc3d.json");
    serde_json::from_str::<Value>(text)
        .unwrap()
        .as_array()
        .unwrap()
        .clone()
}

/// Asserts `p`'s samples at the reference's frames equal the reference's, to 1e-6 m.
fn assert_samples(name: &str, p: &bodykit_c3d::Points, frames: &serde_json::Map<String, Value>) {
    for (t, points) in frames {
        let t: usize = t.parse().unwrap();
        let expected = points.as_array().unwrap();
        assert_eq!(expected.len(), p.n_points(), "{name}");
        for (i, e) in expected.iter().enumerate() {
            match (e.as_array(), p.get(t, i)) {
                (None, None) => {}
                (Some(e), Some(got)) => {
                    for c in 0..3 {
                        let want = e[c].as_f64().unwrap();
                        assert!(
                            (got[c] - want).abs() <= 1e-6,
                            "{name}: frame {t} point {i} ({}) axis {c}: {} vs {want}",
                            p.labels[i],
                            got[c]
                        );
                    }
                }
                (e, got) => panic!("{name}: frame {t} point {i}: reference {e:?}, bodykit {got:?}"),
            }
        }
    }
}

#[test]
fn reference_covers_every_c3d_file() {
    let mut on_disk: Vec<String> = std::fs::read_dir(mocap_dir())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.to_ascii_lowercase().ends_with(".c3d"))
        .collect();
    let mut referenced: Vec<String> = reference()
        .iter()
        .map(|r| r["file"].as_str().unwrap().to_string())
        .collect();
    on_disk.sort();
    referenced.sort();
    assert_eq!(on_disk, referenced);
    assert!(on_disk.len() >= 12);
}

#[test]
fn every_file_matches_ezc3d() {
    for r in reference() {
        let name = r["file"].as_str().unwrap();
        let c3d = C3d::read(mocap_dir().join(name)).unwrap_or_else(|e| panic!("{e}"));
        let p = &c3d.points;
        let labels: Vec<&str> = r["labels"]
            .as_array()
            .unwrap()
            .iter()
            .map(|l| l.as_str().unwrap())
            .collect();
        assert_eq!(p.labels, labels, "{name}: labels");
        assert_eq!(
            p.n_points(),
            r["n_points"].as_u64().unwrap() as usize,
            "{name}"
        );
        assert_eq!(p.rate, r["point_rate"].as_f64().unwrap(), "{name}: rate");
        assert_eq!(
            p.first_frame as u64,
            r["first_frame"].as_u64().unwrap(),
            "{name}: first frame"
        );
        assert_eq!(
            p.last_frame() as u64,
            r["last_frame"].as_u64().unwrap(),
            "{name}: last frame"
        );
        assert_eq!(
            p.n_frames as u64,
            r["n_frames"].as_u64().unwrap(),
            "{name}: frames"
        );
        assert_eq!(p.units, r["units"].as_str().unwrap(), "{name}: units");
        let mut frames = r["sample_frames_m"].as_object().unwrap().clone();
        assert_eq!(frames.len(), 3, "{name}");
        let mut invalid = r["invalid_fraction"].as_f64().unwrap();
        if let Some(second) = pyc3d_reference().into_iter().find(|s| s["file"] == name) {
            // Frame 0 does not depend on the frame stride: ezc3d's reading still holds there.
            frames.retain(|t, _| t == "0");
            assert_samples(name, p, &frames);
            frames = second["sample_frames_m"].as_object().unwrap().clone();
            invalid = second["invalid_fraction"].as_f64().unwrap();
            assert_eq!(
                p.n_frames as u64,
                second["n_frames"].as_u64().unwrap(),
                "{name}"
            );
            assert_ne!(
                invalid,
                r["invalid_fraction"].as_f64().unwrap(),
                "{name}: ezc3d fixed?"
            );
            assert_smooth(name, p);
        }
        assert!(
            (p.invalid_fraction() - invalid).abs() < 1e-12,
            "{name}: invalid fraction {} vs {invalid}",
            p.invalid_fraction()
        );
        assert_samples(name, p, &frames);
    }
}

/// Valid markers move less than 5 cm between consecutive frames (at ≥ 100 Hz), on average.
fn assert_smooth(name: &str, p: &bodykit_c3d::Points) {
    let (mut sum, mut n) = (0.0, 0usize);
    for t in 1..p.n_frames {
        for i in 0..p.n_points() {
            if let (Some(a), Some(b)) = (p.get(t - 1, i), p.get(t, i)) {
                sum += (0..3).map(|c| (a[c] - b[c]).powi(2)).sum::<f64>().sqrt();
                n += 1;
            }
        }
    }
    assert!(
        n > 0 && sum / (n as f64) < 0.05,
        "{name}: mean step {} m",
        sum / n as f64
    );
}

#[test]
fn processor_formats_of_the_real_files() {
    use bodykit_c3d::{PointKind, Processor};
    let dec = C3d::read(mocap_dir().join("c3dorg_Sample04_sub_labels.c3d")).unwrap();
    assert_eq!(dec.processor, Processor::Dec);
    // Vicon model outputs listed in POINT:ANGLES/FORCES/MOMENTS/POWERS are marked as such.
    let kind = |label: &str| {
        let i = dec.points.labels.iter().position(|l| l == label).unwrap();
        dec.points.kinds[i]
    };
    assert_eq!(kind("Matt:LHipAngles"), PointKind::Angle);
    assert_eq!(kind("Matt:RHipForce"), PointKind::Force);
    assert_eq!(kind("Matt:LKneeMoment"), PointKind::Moment);
    assert_eq!(kind("Matt:LAnklePower"), PointKind::Power);
    assert_eq!(kind("Matt:LASI"), PointKind::Marker);
    assert_eq!(kind("Matt:PELO"), PointKind::Marker);
    let intel = C3d::read(mocap_dir().join("cmu_85_02.c3d")).unwrap();
    assert_eq!(intel.processor, Processor::Intel);
}
