//! Hostile npz, compact-model and parameter files (issue #23) give clear errors naming the file
//! and field instead of aborting on huge allocations or posing to non-finite vertices. The bad
//! files are crafted here byte by byte; each crafted format is first shown to load when honest.

mod common;

use bodykit_smpl::BodyParams;
use std::path::{Path, PathBuf};

use bodykit_smpl::params::{BETA_LIMIT, POSE_LIMIT, TRANS_LIMIT};
use bodykit_smpl::{compact, BatchModel, Model, Params, Skinning};
use glam::DVec3;

/// An `.npy` member: `descr` and `shape` as numpy writes them into the header, then `data`.
fn npy(descr: &str, shape: &str, data: &[u8]) -> Vec<u8> {
    let mut header = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape}, }}");
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    out.extend_from_slice(data);
    out
}

fn f8(values: &[f64]) -> Vec<u8> {
    values.iter().flat_map(|x| x.to_le_bytes()).collect()
}

/// CRC-32 (IEEE), bit by bit: what zip stores per entry.
fn crc32(data: &[u8]) -> u32 {
    !data.iter().fold(!0u32, |mut c, &b| {
        c ^= b as u32;
        for _ in 0..8 {
            c = if c & 1 == 1 {
                c >> 1 ^ 0xEDB8_8320
            } else {
                c >> 1
            };
        }
        c
    })
}

/// A zip archive of deflate entries (each one stored deflate block, < 64 KiB) whose headers
/// declare `declared` uncompressed bytes (zip64 sizes), or the true size when `None`.
fn zip(entries: &[(&str, Vec<u8>, Option<u64>)]) -> Vec<u8> {
    let (mut out, mut central) = (Vec::new(), Vec::new());
    for (name, data, declared) in entries {
        let mut packed = vec![1u8];
        packed.extend_from_slice(&(data.len() as u16).to_le_bytes());
        packed.extend_from_slice(&(!(data.len() as u16)).to_le_bytes());
        packed.extend_from_slice(data);
        let size = declared.unwrap_or(data.len() as u64);
        let mut extra = vec![1, 0, 16, 0];
        extra.extend_from_slice(&size.to_le_bytes());
        extra.extend_from_slice(&(packed.len() as u64).to_le_bytes());
        // version 4.5, no flags, deflate, time/date 0, crc, sizes in the zip64 extra field.
        let mut common = vec![45, 0, 0, 0, 8, 0, 0, 0, 0, 0];
        common.extend_from_slice(&crc32(data).to_le_bytes());
        common.extend_from_slice(&[0xFF; 8]);
        common.extend_from_slice(&(name.len() as u16).to_le_bytes());
        common.extend_from_slice(&(extra.len() as u16).to_le_bytes());
        central.extend_from_slice(&0x0201_4b50u32.to_le_bytes());
        central.extend_from_slice(&[45, 0]);
        central.extend_from_slice(&common);
        central.extend_from_slice(&[0; 8]); // comment length, disk, internal, external attributes
        central.extend_from_slice(&[0; 2]);
        central.extend_from_slice(&(out.len() as u32).to_le_bytes());
        central.extend_from_slice(name.as_bytes());
        central.extend_from_slice(&extra);
        out.extend_from_slice(&0x0403_4b50u32.to_le_bytes());
        out.extend_from_slice(&common);
        out.extend_from_slice(name.as_bytes());
        out.extend_from_slice(&extra);
        out.extend_from_slice(&packed);
    }
    let at = out.len() as u32;
    out.extend_from_slice(&central);
    out.extend_from_slice(&0x0605_4b50u32.to_le_bytes());
    out.extend_from_slice(&[0; 4]);
    for _ in 0..2 {
        out.extend_from_slice(&(entries.len() as u16).to_le_bytes());
    }
    out.extend_from_slice(&(central.len() as u32).to_le_bytes());
    out.extend_from_slice(&at.to_le_bytes());
    out.extend_from_slice(&[0; 2]);
    out
}

/// Writes `bytes` as `name` in `dir` and returns its path.
fn write(dir: &tempfile::TempDir, name: &str, bytes: &[u8]) -> PathBuf {
    let path = dir.path().join(name);
    std::fs::write(&path, bytes).unwrap();
    path
}

fn params_err(path: &Path) -> String {
    Params::load(path).unwrap_err().to_string()
}

/// Asserts `err` names the file and holds every one of `parts`.
fn assert_names(err: &str, path: &Path, parts: &[&str]) {
    assert!(err.starts_with(&path.display().to_string()), "{err}");
    for p in parts {
        assert!(err.contains(p), "`{p}` not in: {err}");
    }
}

/// Poses (2, 72) with distinct values, betas (10,), trans (2, 3).
fn params_entries() -> Vec<(&'static str, Vec<u8>, Option<u64>)> {
    let poses: Vec<f64> = (0..144).map(|i| (i as f64 - 72.0) / 100.0).collect();
    vec![
        ("poses.npy", npy("<f8", "(2, 72)", &f8(&poses)), None),
        ("betas.npy", npy("<f8", "(10,)", &f8(&[0.5; 10])), None),
        (
            "trans.npy",
            npy("<f8", "(2, 3)", &f8(&[0., 1., 2., 3., 4., 5.])),
            None,
        ),
    ]
}

#[test]
fn the_crafted_archive_loads_when_honest() {
    let dir = tempfile::tempdir().unwrap();
    let path = write(&dir, "p.npz", &zip(&params_entries()));
    let p = Params::load(&path).unwrap();
    assert_eq!((p.num_bodies(), p.pose_dim, p.num_betas), (2, 72, 10));
    assert_eq!(p.poses[73], 0.01);
    assert_eq!(
        p.trans,
        vec![DVec3::new(0., 1., 2.), DVec3::new(3., 4., 5.)]
    );
}

/// The checked reader still reads every layout numpy writes (fixtures/npy_layouts/make.py):
/// Fortran order under a version-2 header, big-endian f4, strings, skipped object arrays.
#[test]
fn numpy_layouts_read_as_the_plain_file() {
    let layouts = common::fixture("npy_layouts/layouts.npz");
    let fields = bodykit_io::npz::read_npz(&layouts).unwrap();
    assert_eq!(
        fields.get("gender"),
        Some(&bodykit_io::array::Field::Text(vec!["female".into()]))
    );
    assert!(!fields.contains_key("extra"));
    let plain = Params::load(&common::fixture("npy_layouts/plain.npz")).unwrap();
    let read = Params::load(&layouts).unwrap();
    assert_eq!(read.framerate, Some(120.0));
    assert_eq!(
        Params {
            source: plain.source.clone(),
            ..read
        },
        plain
    );
}

/// The caps leave room for deflate's best ratio: 8 MB of zeros compressed ~1000:1 still load.
#[test]
fn a_maximally_compressed_array_loads() {
    use std::io::Write;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("zeros.npz");
    let mut zip = zip::ZipWriter::new(std::fs::File::create(&path).unwrap());
    let opts = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated)
        .compression_level(Some(9));
    zip.start_file("zeros.npy", opts).unwrap();
    zip.write_all(&npy("<f8", "(1000000,)", &vec![0; 8_000_000]))
        .unwrap();
    zip.finish().unwrap();
    let ratio = 8e6 / std::fs::metadata(&path).unwrap().len() as f64;
    assert!(ratio > 900.0, "ratio {ratio}");
    let fields = bodykit_io::npz::read_npz(&path).unwrap();
    let zeros = bodykit_io::npz::expect_array(&fields, "zeros.npz", "zeros").unwrap();
    assert_eq!(zeros.shape, [1_000_000]);
    assert!(zeros.data.iter().all(|&x| x == 0.0));
}

/// Case 2: a zip64 entry claiming 2⁴⁰ bytes is refused before anything is allocated.
#[test]
fn an_entry_claiming_2_to_the_40_bytes_is_refused_for_params_and_models() {
    let dir = tempfile::tempdir().unwrap();
    let mut entries = params_entries();
    entries[0].2 = Some(1 << 40);
    let path = write(&dir, "p.npz", &zip(&entries));
    let err = params_err(&path);
    assert_names(&err, &path, &["`poses`", "declares 1099511627776 bytes"]);

    let model = [(
        "v_template.npy",
        npy("<f8", "(2, 3)", &f8(&[0.0; 6])),
        Some(1 << 40),
    )];
    let path = write(&dir, "model.npz", &zip(&model));
    let err = Model::load_file(&path).unwrap_err().to_string();
    assert_names(
        &err,
        &path,
        &["`v_template`", "declares 1099511627776 bytes"],
    );
}

/// An entry declaring more than its npy header says is refused, as is one declaring less.
#[test]
fn an_entry_whose_size_disagrees_with_its_header_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    for declared in [2000, 100] {
        let mut entries = params_entries();
        entries[2].2 = Some(declared);
        let path = write(&dir, "p.npz", &zip(&entries));
        assert_names(&params_err(&path), &path, &["`trans`"]);
    }
    // A flipped data byte fails the entry's CRC.
    let mut bytes = zip(&params_entries());
    let trans = f8(&[0., 1., 2., 3., 4., 5.]);
    let at = bytes.windows(48).position(|w| w == trans).unwrap();
    bytes[at + 8] ^= 1;
    let path = write(&dir, "p.npz", &bytes);
    assert_names(&params_err(&path), &path, &["`trans`", "checksum"]);
    let mut entries = params_entries();
    entries[2].1 = npy("<f8", "(100, 3)", &f8(&[0.0; 2]));
    let path = write(&dir, "p.npz", &zip(&entries));
    let err = params_err(&path);
    assert_names(&err, &path, &["`trans`", "(100, 3)", "needs 2400 bytes"]);
}

/// Case 3: a 244-byte file whose `poses` is (10¹², 0) is refused, not allocated by its rows.
#[test]
fn a_zero_size_shape_with_huge_rows_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let bytes = zip(&[("poses.npy", npy("<f8", "(1000000000000, 0)", &[]), None)]);
    assert!(bytes.len() < 300, "{} bytes", bytes.len());
    let path = write(&dir, "p.npz", &bytes);
    let err = params_err(&path);
    assert_names(&err, &path, &["`poses`", "dimension 1000000000000"]);
    // Twelve dimensions of 100 overflow 64 bits while each is below the entry's size.
    let shape = format!("({})", ["100"; 12].join(", "));
    let path = write(
        &dir,
        "p.npz",
        &zip(&[("poses.npy", npy("<f8", &shape, &[]), None)]),
    );
    assert_names(&params_err(&path), &path, &["`poses`", "more than 2^64"]);
}

/// Case 4: compact model headers whose sizes the file cannot hold, or that overflow.
#[test]
fn compact_sizes_beyond_the_file_are_refused() {
    let model = common::synth();
    let bytes = compact::encode(&model).unwrap();
    assert_eq!(compact::decode(&bytes, "m.bkm").unwrap().faces, model.faces);
    let patched = |fields: &[(usize, u32)], len: usize| {
        let mut b = bytes.clone();
        for &(at, x) in fields {
            b[at..at + 4].copy_from_slice(&x.to_le_bytes());
        }
        b.resize(len.max(b.len()), 0);
        compact::decode(&b, "m.bkm").unwrap_err().to_string()
    };
    let (n, k, nb) = (13, 21, 25);
    let err = patched(&[(n, 1 << 31)], 0);
    assert!(err.starts_with("m.bkm: "), "{err}");
    assert!(
        err.contains("N = 2147483648") && err.contains("at least"),
        "{err}"
    );
    let err = patched(&[(n, 1 << 31), (nb, u32::MAX)], 0);
    assert!(err.contains("more than 2^64"), "{err}");
    let err = patched(&[(n, 40_000), (k, 80_000)], 1 << 20);
    assert!(
        err.contains("80000 joints; the compact format stores at most 256"),
        "{err}"
    );
}

/// The non-finite parameters: 1e300 and NaN are refused, naming the value's index.
#[test]
fn out_of_range_parameters_are_refused_naming_the_value() {
    let dir = tempfile::tempdir().unwrap();
    let poses: Vec<f64> = (0..4 * 72)
        .map(|i| if i == 3 * 72 + 17 { 1e300 } else { 0.1 })
        .collect();
    let mut nan_betas = [0.0; 10];
    nan_betas[4] = f64::NAN;
    let cases = [
        (
            "poses.npy",
            npy("<f8", "(4, 72)", &f8(&poses)),
            "poses[3, 17] = 1e300 is outside the accepted ±1e4 rad",
        ),
        (
            "betas.npy",
            npy("<f8", "(10,)", &f8(&nan_betas)),
            "betas[4] = NaN is not finite",
        ),
        (
            "trans.npy",
            npy("<f8", "(2, 3)", &f8(&[0., 0., 0., 0., 2e6, 0.])),
            "trans[1, 1] = 2e6",
        ),
        (
            "mocap_framerate.npy",
            npy("<f8", "()", &f8(&[f64::INFINITY])),
            "`mocap_framerate`",
        ),
    ];
    for (name, array, message) in cases {
        let mut entries = params_entries();
        entries.retain(|e| e.0 != name);
        entries.push((name, array, None));
        let path = write(&dir, "p.npz", &zip(&entries));
        assert_names(&params_err(&path), &path, &[message]);
    }
}

/// Values at the limits still pose to finite vertices, in f64 and in the CLI's batched f32, while
/// the 1e300 does not (why `Params` refuses it).
#[test]
fn parameters_at_the_limits_give_finite_vertices() {
    for model in [common::synth(), Model::load("default").unwrap()] {
        let k = model.num_joints();
        let pose: Vec<f64> = (0..3 * k)
            .map(|i| if i % 2 == 0 { POSE_LIMIT } else { -POSE_LIMIT })
            .collect();
        let betas = vec![BETA_LIMIT; model.num_betas];
        let trans = DVec3::new(TRANS_LIMIT, -TRANS_LIMIT, TRANS_LIMIT);
        for skinning in [Skinning::Lbs, Skinning::Dqbs] {
            let out = model
                .forward(
                    &BodyParams::new(betas.to_vec(), pose.to_vec(), trans),
                    skinning,
                )
                .unwrap();
            assert!(out.vertices.iter().all(|v| v.is_finite()));
            let batch = BatchModel::<f32>::new(&model)
                .forward(&betas, betas.len(), &pose, trans.as_ref(), skinning)
                .unwrap();
            assert!(batch.vertices.iter().all(|x| x.is_finite()));
        }
        let huge = vec![1e300; 3 * k];
        let out = model.forward(
            &BodyParams::new([], huge.to_vec(), DVec3::ZERO),
            Skinning::Lbs,
        );
        assert!(out.unwrap().vertices.iter().any(|v| !v.is_finite()));
    }
}
