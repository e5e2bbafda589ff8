//! Asset loading and the macro-target rules of FORMAT.md, checked against the numbers it states.

use bodykit_smpl::joints::{self, NUM_JOINTS};
use bodykit_train::makehuman::{Assets, BaseMesh, Factor, MacroParams};
use bodykit_train::sampling::Ranges;
use bodykit_train::shape_family::ShapeFamily;
use bodykit_train::skeleton;
use std::collections::HashMap;
use std::ops::ControlFlow;
use std::path::PathBuf;
use std::sync::OnceLock;

fn makehuman() -> PathBuf {
    bodykit_testdata::test_data("makehuman")
}

/// Adult assets, loaded once for all tests of this file.
fn assets() -> &'static Assets {
    static ASSETS: OnceLock<Assets> = OnceLock::new();
    ASSETS.get_or_init(|| {
        Assets::load(&makehuman(), |f| Ranges::female().can_weight(f), &|_, _| {
            ControlFlow::Continue(())
        })
        .unwrap()
    })
}

#[test]
fn body_mesh_is_the_watertight_body_group() {
    let mesh = &assets().mesh;
    assert_eq!(mesh.vertices.len(), 19_158);
    assert_eq!(mesh.body_vertex_count(), 13_380);
    assert_eq!(mesh.body_quads.len(), 13_378);
    let tris = mesh.body_triangles();
    assert_eq!(tris.len(), 26_756);
    // Watertight and consistently oriented: every directed edge appears once, its reverse once.
    let mut edges: HashMap<(u32, u32), usize> = HashMap::new();
    for t in &tris {
        for k in 0..3 {
            *edges.entry((t[k], t[(k + 1) % 3])).or_default() += 1;
        }
    }
    for (&(a, b), &count) in &edges {
        assert_eq!(count, 1, "directed edge {a}->{b} used {count} times");
        assert_eq!(edges.get(&(b, a)), Some(&1), "edge {a}-{b} is a border");
    }
    // Euler characteristic 2 (genus 0) and outward normals (positive enclosed volume, m³).
    let used: std::collections::HashSet<u32> = tris.iter().flatten().copied().collect();
    assert_eq!(
        used.len() as i64 - edges.len() as i64 / 2 + tris.len() as i64,
        2
    );
    let v = &mesh.vertices;
    let volume: f64 = tris
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| v[i as usize]);
            (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
                + a[2] * (b[0] * c[1] - b[1] * c[0]))
                / 6.0
        })
        .sum();
    assert!((0.04..0.12).contains(&volume), "body volume {volume} m³");
}

#[test]
fn macro_factors_partition_unity() {
    use Factor::*;
    for x in [0.0, 0.1, 0.25, 0.5, 0.6, 0.9, 1.0] {
        let p = MacroParams {
            gender: x,
            age: x,
            muscle: x,
            weight: x,
            height: x,
            proportions: x,
            ..Default::default()
        };
        let sum = |fs: &[Factor]| fs.iter().map(|&f| p.factor(f)).sum::<f64>();
        assert!((sum(&[Female, Male]) - 1.0).abs() < 1e-12);
        assert!((sum(&[MinMuscle, AverageMuscle, MaxMuscle]) - 1.0).abs() < 1e-12);
        assert!((sum(&[MinWeight, AverageWeight, MaxWeight]) - 1.0).abs() < 1e-12);
        if x >= 0.1875 {
            assert!(
                (sum(&[Baby, Child, Young, Old]) - 1.0).abs() < 1e-3,
                "age {x}"
            );
        }
    }
    // FORMAT.md's age anchors: 0.5 → young only; 1 → old only; 0.1875 → child only.
    let age = |a: f64| MacroParams {
        age: a,
        ..Default::default()
    };
    assert_eq!((age(0.5).factor(Young), age(0.5).factor(Old)), (1.0, 0.0));
    assert_eq!((age(1.0).factor(Young), age(1.0).factor(Old)), (0.0, 1.0));
    assert!((age(0.1875).factor(Child) - 1.0).abs() < 1e-3 && age(0.1875).factor(Young) == 0.0);
}

#[test]
fn default_human_matches_format_md() {
    let family = ShapeFamily::new(assets()).unwrap();
    let w = family.weights(&[MacroParams::default()]);
    // Only the six race-gender-young targets are non-zero, 1/6 each.
    let nonzero: Vec<(usize, f64)> = (0..w.ncols())
        .map(|t| (t, w[(0, t)]))
        .filter(|&(_, x)| x != 0.0)
        .collect();
    assert_eq!(
        nonzero.len(),
        6,
        "{:?}",
        nonzero
            .iter()
            .map(|&(t, _)| &family.names[t])
            .collect::<Vec<_>>()
    );
    assert!(nonzero.iter().all(|&(_, x)| (x - 1.0 / 6.0).abs() < 1e-12));
    let body = family.vertices(&w);
    let ys: Vec<f64> = (0..family.num_vertices)
        .map(|v| body[(0, 3 * v + 1)])
        .collect();
    let height =
        ys.iter().cloned().fold(f64::MIN, f64::max) - ys.iter().cloned().fold(f64::MAX, f64::min);
    assert!(
        (height - 1.659).abs() < 0.0015,
        "default human is {height} m tall"
    );
    // Joint-cube centres relative to the pelvis (FORMAT.md's table, ±2 mm).
    let j = family.joints(&w);
    let rel = |k: usize| [0, 1, 2].map(|c| j[(0, 3 * k + c)] - j[(0, c)]);
    let close = |a: f64, b: f64| (a - b).abs() < 0.002;
    assert!(
        close(rel(joints::LEFT_HIP)[0], 0.101)
            && close(rel(joints::RIGHT_HIP)[0], -0.101)
            && close(rel(joints::LEFT_HIP)[1], -0.008)
    );
    assert!(close(rel(joints::LEFT_KNEE)[1], -0.399) && close(rel(joints::RIGHT_ANKLE)[1], -0.805));
    for (k, y) in [
        (joints::SPINE1, 0.080),
        (joints::SPINE2, 0.146),
        (joints::SPINE3, 0.221),
        (joints::NECK, 0.540),
        (joints::HEAD, 0.641),
    ] {
        assert!(close(rel(k)[1], y), "{} at {:?}", joints::NAMES[k], rel(k));
    }
    assert!(
        close(rel(joints::LEFT_SHOULDER)[0], 0.170)
            && close(rel(joints::RIGHT_SHOULDER)[0], -0.170)
            && close(rel(joints::LEFT_SHOULDER)[1], 0.446)
    );
}

#[test]
fn merged_skin_weights_follow_the_mapping_table() {
    let a = assets();
    let n = a.mesh.body_vertex_count();
    let all = skeleton::merge_weights(&a.weights, n, NUM_JOINTS).unwrap();
    let influences = |w: &[f64]| {
        w.chunks_exact(NUM_JOINTS)
            .map(|r| r.iter().filter(|&&x| x > 0.0).count())
            .collect::<Vec<_>>()
    };
    let counts = influences(&all);
    let mean = counts.iter().sum::<usize>() as f64 / n as f64;
    assert!((mean - 1.65).abs() < 0.01, "mean influences {mean}");
    assert_eq!(counts.iter().max(), Some(&6));
    let cut = skeleton::merge_weights(&a.weights, n, 4).unwrap();
    for (v, (row, full)) in cut
        .chunks_exact(NUM_JOINTS)
        .zip(all.chunks_exact(NUM_JOINTS))
        .enumerate()
    {
        assert!((row.iter().sum::<f64>() - 1.0).abs() < 1e-12, "vertex {v}");
        assert!(row.iter().filter(|&&x| x > 0.0).count() <= 4);
        // Kept weights are the largest ones, rescaled by at most 1/(1 − 3.4 %).
        for (&c, &f) in row.iter().zip(full) {
            assert!(
                c == 0.0 || (c / f >= 1.0 - 1e-12 && c / f <= 1.0 / 0.965),
                "vertex {v}: {f} → {c}"
            );
        }
    }
    // Every bone of the rig maps to a joint, fingers to the hands, sides to their own joint.
    assert_eq!(skeleton::joint_of_bone("index_02_l"), Some(22));
    assert_eq!(skeleton::joint_of_bone("thumb_01_r"), Some(23));
    assert_eq!(skeleton::joint_of_bone("upperarm_l"), Some(16));
    assert_eq!(skeleton::joint_of_bone("Root"), Some(0));
    assert_eq!(skeleton::joint_of_bone("tail"), None);
}

#[test]
fn bad_assets_give_errors_naming_the_file() {
    let tmp = std::env::temp_dir().join(format!("bodykit-train-bad-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).unwrap();
    let missing = tmp.join("nope.obj.gz");
    let err = BaseMesh::parse(&missing).err().unwrap().to_string();
    assert!(err.contains("nope.obj.gz"), "{err}");

    let broken = tmp.join("broken.obj.gz");
    let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
    std::io::Write::write_all(&mut gz, b"v 0 0 0\nv 1 x 0\n").unwrap();
    std::fs::write(&broken, gz.finish().unwrap()).unwrap();
    let err = BaseMesh::parse(&broken).err().unwrap().to_string();
    assert!(
        err.contains("broken.obj.gz") && err.contains("line 2"),
        "{err}"
    );

    let not_gzip = tmp.join("plain.target.gz");
    std::fs::write(&not_gzip, b"0 1 2 3\n").unwrap();
    let err = bodykit_train::makehuman::Target::parse(&not_gzip, 10)
        .err()
        .unwrap()
        .to_string();
    assert!(err.contains("plain.target.gz"), "{err}");

    let err = Assets::load(&tmp, |_| true, &|_, _| ControlFlow::Continue(()))
        .err()
        .unwrap()
        .to_string();
    assert!(err.contains("base.obj.gz"), "{err}");
    std::fs::remove_dir_all(&tmp).unwrap();
}
