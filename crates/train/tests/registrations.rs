//! Registrations on disk: npz and OBJ/PLY folders round trip, subject ids follow sorted names,
//! and bad input (wrong vertex count, non-finite vertices, missing keys, too few subjects) is an
//! error naming the file.

use bodykit_io::npz::Compression;
use bodykit_smpl::export::{obj, ply};
use bodykit_train::Registrations;
use glam::DVec3;
use std::path::{Path, PathBuf};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "bodykit-registrations-{}-{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn mesh(seed: f64, n: usize) -> Vec<DVec3> {
    (0..n)
        .map(|i| {
            let t = seed + i as f64;
            DVec3::new(t.sin(), (1.3 * t).cos(), 0.01 * t)
        })
        .collect()
}

const FACES: [[u32; 3]; 2] = [[0, 1, 2], [1, 3, 2]];

/// An npz with `vertices` f64 of `shape` and `subject` i64 (either may be left out).
fn write_npz(path: &Path, vertices: Option<(&[u64], &[f64])>, subject: Option<&[i64]>) {
    bodykit_io::npz::write_npz(path, Compression::Deflated, |npz| {
        if let Some((shape, data)) = vertices {
            npz.array("vertices", shape, data)?;
        }
        if let Some(ids) = subject {
            npz.array("subject", &[ids.len() as u64], ids)?;
        }
        Ok(())
    })
    .unwrap();
}

#[test]
fn npz_round_trips_exactly() {
    let dir = scratch("npz");
    let regs = Registrations::new(
        vec![mesh(0.0, 5), mesh(1.0, 5), mesh(2.0, 5)],
        vec![4, 4, 9],
        5,
        "mem",
    )
    .unwrap();
    let path = dir.join("regs.npz");
    regs.save_npz(&path).unwrap();
    let back = Registrations::load(&path, 5).unwrap();
    assert_eq!(back.vertices, regs.vertices);
    assert_eq!(back.subject, regs.subject);
    assert_eq!(back.subjects(), vec![4, 9]);
    assert_eq!(back.of_subject(4), vec![0, 1]);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn folder_subjects_are_sorted_subfolder_names() {
    let dir = scratch("folder");
    for (who, seeds) in [("bob", [0.0, 1.0]), ("alice", [2.0, 3.0])] {
        std::fs::create_dir_all(dir.join(who)).unwrap();
        obj::write(&dir.join(who).join("a.obj"), &mesh(seeds[0], 4), &FACES).unwrap();
        ply::write(&dir.join(who).join("b.ply"), &mesh(seeds[1], 4), &FACES).unwrap();
    }
    // An ASCII PLY with an extra property before x, directly in the folder: its own subject "carol".
    let m = mesh(7.0, 4);
    let mut text = String::from("ply\nformat ascii 1.0\nelement vertex 4\nproperty uchar flag\nproperty float x\nproperty float y\nproperty float z\nelement face 0\nproperty list uchar int vertex_indices\nend_header\n");
    for p in &m {
        text += &format!("1 {} {} {}\n", p[0], p[1], p[2]);
    }
    std::fs::write(dir.join("carol.ply"), text).unwrap();
    std::fs::write(dir.join("notes.txt"), "ignored").unwrap();
    let regs = Registrations::load(&dir, 4).unwrap();
    assert_eq!(regs.subject, vec![0, 0, 1, 1, 2]);
    let expect = [mesh(2.0, 4), mesh(3.0, 4), mesh(0.0, 4), mesh(1.0, 4), m];
    for (got, want) in regs.vertices.iter().zip(&expect) {
        for (a, b) in got.iter().zip(want) {
            for c in 0..3 {
                // OBJ holds the exact decimal; PLY float32.
                assert!((a[c] - b[c]).abs() < 1e-6, "{a:?} vs {b:?}");
            }
        }
    }
    assert_eq!(regs.vertices[0], expect[0], "OBJ is exact");
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn bad_input_names_the_file() {
    let dir = scratch("bad");
    // Wrong vertex count in one OBJ of a folder.
    std::fs::create_dir_all(dir.join("s")).unwrap();
    obj::write(&dir.join("s").join("good.obj"), &mesh(0.0, 4), &FACES).unwrap();
    obj::write(
        &dir.join("s").join("short.obj"),
        &mesh(0.0, 3),
        &[[0, 1, 2]],
    )
    .unwrap();
    let err = Registrations::load(&dir, 4).unwrap_err().to_string();
    assert!(
        err.contains("short.obj") && err.contains("3 vertices, the template has 4"),
        "{err}"
    );
    // Non-finite vertex in an OBJ.
    std::fs::remove_file(dir.join("s").join("short.obj")).unwrap();
    std::fs::write(
        dir.join("s").join("nan.obj"),
        "v 0 0 0\nv 1 0 0\nv nan 1 0\nv 0 0 1\n",
    )
    .unwrap();
    let err = Registrations::load(&dir, 4).unwrap_err().to_string();
    assert!(
        err.contains("nan.obj") && err.contains("vertex 2 is not finite"),
        "{err}"
    );

    let npz = dir.join("r.npz");
    let mut data: Vec<f64> = mesh(0.0, 4)
        .into_iter()
        .chain(mesh(1.0, 4))
        .flat_map(|p| p.to_array())
        .collect();
    data[13] = f64::INFINITY;
    write_npz(&npz, Some((&[2, 4, 3], &data)), Some(&[0, 1]));
    let err = Registrations::load(&npz, 4).unwrap_err().to_string();
    assert!(
        err.contains("r.npz") && err.contains("registration 1: vertex 0 is not finite"),
        "{err}"
    );
    write_npz(&npz, Some((&[2, 4, 3], &data)), None);
    let err = Registrations::load(&npz, 4).unwrap_err().to_string();
    assert!(
        err.contains("r.npz") && err.contains("missing key `subject`"),
        "{err}"
    );
    write_npz(&npz, None, Some(&[0, 1]));
    let err = Registrations::load(&npz, 4).unwrap_err().to_string();
    assert!(err.contains("missing key `vertices`"), "{err}");
    data[13] = 0.0;
    write_npz(&npz, Some((&[2, 4, 3], &data)), Some(&[0, -1]));
    let err = Registrations::load(&npz, 4).unwrap_err().to_string();
    assert!(err.contains("`subject[1]` is -1"), "{err}");
    write_npz(&npz, Some((&[2, 4, 3], &data)), Some(&[0, 1]));
    let err = Registrations::load(&npz, 5).unwrap_err().to_string();
    assert!(
        err.contains("r.npz") && err.contains("registration 0: 4 vertices, the template has 5"),
        "{err}"
    );
    write_npz(&npz, Some((&[8, 3], &data)), Some(&[0, 1]));
    let err = Registrations::load(&npz, 4).unwrap_err().to_string();
    assert!(err.contains("should be (R, N, 3)"), "{err}");

    // Degenerate: 2 subjects cannot give 2 components.
    let regs = Registrations::load(
        &{
            write_npz(&npz, Some((&[2, 4, 3], &data)), Some(&[0, 1]));
            npz.clone()
        },
        4,
    )
    .unwrap();
    let err = regs.require_subjects(2).unwrap_err().to_string();
    assert!(
        err.contains("r.npz") && err.contains("2 subjects cannot give 2 shape components"),
        "{err}"
    );
    assert!(regs.require_subjects(1).is_ok());
    let err = Registrations::load(&dir.join("missing.npz"), 4)
        .unwrap_err()
        .to_string();
    assert!(err.contains("missing.npz"), "{err}");
    let _ = std::fs::remove_dir_all(dir);
}
