//! Bad C3D input gives a typed error naming the file and the problem, never a panic:
//! truncation anywhere, section pointers past the end, absurd counts, non-UTF-8 labels, NaN
//! coordinates, unknown processors; plus the committed fuzz regression inputs.

use std::path::PathBuf;

use bodykit_c3d::{write_bytes, C3d, Points, Problem, WriteOptions, BLOCK};
use bodykit_testdata::test_data;

fn mocap(name: &str) -> PathBuf {
    test_data(&format!("mocap/{name}"))
}

/// A small valid float file: 3 points (labels A, BB, CCC), 4 frames.
fn small_file() -> Vec<u8> {
    let points = Points::markers(
        vec!["A".into(), "BB".into(), "CCC".into()],
        100.0,
        (0..12).map(|k| [k as f64 * 0.01, 0.2, 0.3]).collect(),
    );
    write_bytes(&points, &WriteOptions::default()).unwrap()
}

/// Start of the data section of a file written by `small_file`.
fn data_start(file: &[u8]) -> usize {
    (u16::from_le_bytes([file[16], file[17]]) as usize - 1) * BLOCK
}

fn find(hay: &[u8], needle: &[u8]) -> usize {
    hay.windows(needle.len()).position(|w| w == needle).unwrap()
}

#[test]
fn every_truncation_of_real_files_errors_or_reads_whole_frames() {
    for name in [
        "cmu_85_02.c3d",
        "c3dorg_Sample04_sub_labels.c3d",
        "ezc3d_Kistler.c3d",
    ] {
        let full = std::fs::read(mocap(name)).unwrap();
        let whole = C3d::from_bytes(&full).unwrap().points;
        let mut cuts: Vec<usize> = (0..8192.min(full.len())).step_by(3).collect();
        cuts.extend((8192..full.len()).step_by(4099));
        for len in cuts {
            match C3d::from_bytes(&full[..len]) {
                Err(e) => assert!(!e.to_string().is_empty()),
                Ok(c3d) => {
                    // Only ever a prefix of the real frames.
                    let p = c3d.points;
                    assert!(p.n_frames <= whole.n_frames, "{name} cut at {len}");
                    let k = p.positions.len();
                    assert_eq!(p.labels, whole.labels, "{name} cut at {len}");
                    assert!(
                        p.positions
                            .iter()
                            .zip(&whole.positions[..k])
                            .all(|(a, b)| a == b || a[0].is_nan() && b[0].is_nan()),
                        "{name} cut at {len}"
                    );
                }
            }
        }
    }
}

#[test]
fn a_cut_in_the_data_reads_the_whole_frames_and_says_how_many_were_declared() {
    let file = small_file();
    let frame = 3 * 16;
    let cut = &file[..data_start(&file) + 2 * frame + 5];
    let p = C3d::from_bytes(cut).unwrap().points;
    assert_eq!((p.n_frames, p.declared_frames), (2, 4));
    let cut = &file[..data_start(&file) + 5];
    assert!(matches!(
        C3d::from_bytes(cut),
        Err(Problem::NoFrames { declared: 4, .. })
    ));
}

#[test]
fn header_and_section_pointers_past_the_end() {
    assert!(matches!(
        C3d::from_bytes(&[0u8; 100]),
        Err(Problem::TooShort { len: 100 })
    ));
    let mut file = small_file();
    file[1] = 0x51;
    assert!(matches!(
        C3d::from_bytes(&file),
        Err(Problem::NotC3d { found: 0x51 })
    ));
    let mut file = small_file();
    file[0] = 200;
    assert!(matches!(
        C3d::from_bytes(&file),
        Err(Problem::ParametersPastEnd { block: 200, .. })
    ));
    let mut file = small_file();
    file[16..18].copy_from_slice(&5000u16.to_le_bytes());
    assert!(matches!(
        C3d::from_bytes(&file),
        Err(Problem::DataPastEnd { .. })
    ));
}

#[test]
fn parameter_record_sized_past_the_end() {
    let mut file = small_file();
    // LABELS record: name, offset (2), type (1), ndims (1), dims [len, count].
    let at = find(&file, b"LABELS") + 6 + 2 + 2;
    file[at] = 255;
    file[at + 1] = 255;
    let n = file.len();
    let err = C3d::from_bytes(&file[..n.min(BLOCK * 3)]).unwrap_err();
    assert!(matches!(err, Problem::ParameterPastEnd { .. }), "{err}");
    // A parameter of 255 dimensions of 255 each: refused before anything is allocated.
    let mut file = small_file();
    let at = find(&file, b"USED") + 4 + 2 + 1;
    file[at] = 255;
    for b in &mut file[at + 1..at + 256] {
        *b = 255;
    }
    assert!(C3d::from_bytes(&file).is_err());
    let mut file = small_file();
    let at = find(&file, b"USED") + 4 + 2;
    file[at] = 3; // no such data type
    assert!(matches!(
        C3d::from_bytes(&file),
        Err(Problem::ParameterType { code: 3, .. })
    ));
}

#[test]
fn absurd_point_and_frame_counts() {
    // Header point count disagreeing with POINT:USED.
    let mut file = small_file();
    file[2..4].copy_from_slice(&60000u16.to_le_bytes());
    assert!(matches!(
        C3d::from_bytes(&file),
        Err(Problem::PointCount { header: 60000, .. })
    ));
    // 65000 frames declared, 4 present: the 4 are read, the claim is kept.
    let mut file = small_file();
    let at = find(&file, b"FRAMES") + 6 + 2 + 2;
    file[at..at + 2].copy_from_slice(&65000u16.to_le_bytes());
    let p = C3d::from_bytes(&file).unwrap().points;
    assert_eq!((p.n_frames, p.declared_frames), (4, 65000));
}

#[test]
fn non_utf8_labels_unknown_processors_and_units() {
    let mut file = small_file();
    let at = find(&file, b"CCC");
    file[at + 1] = 0xFF;
    // Decoded lossily, with a warning naming the entry and its bytes; the other labels intact.
    let c3d = C3d::from_bytes(&file).unwrap();
    assert_eq!(c3d.points.labels[2], "C\u{FFFD}C");
    assert_eq!(
        c3d.points.labels[..2],
        C3d::from_bytes(&small_file()).unwrap().points.labels[..2]
    );
    assert_eq!(
        c3d.warnings,
        ["POINT:LABELS entry 2 is not UTF-8 (bytes 43 FF 43); read as \"C\u{FFFD}C\""]
    );
    assert!(C3d::from_bytes(&small_file()).unwrap().warnings.is_empty());
    let mut file = small_file();
    file[BLOCK + 3] = 99;
    assert!(matches!(
        C3d::from_bytes(&file),
        Err(Problem::UnknownProcessor { code: 99 })
    ));
    let mut file = small_file();
    let at = find(&file, b"UNITS") + 5 + 2 + 3;
    file[at..at + 2].copy_from_slice(b"in");
    assert!(matches!(C3d::from_bytes(&file), Err(Problem::Units { .. })));
}

#[test]
fn nan_coordinates_error_unless_the_sample_is_invalid() {
    let mut file = small_file();
    // Frame 1, point 1 (BB): x.
    let at = data_start(&file) + 3 * 16 + 16;
    file[at..at + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    match C3d::from_bytes(&file) {
        Err(Problem::NonFinite { label, frame }) => assert_eq!((label.as_str(), frame), ("BB", 1)),
        other => panic!("{other:?}"),
    }
    // With a negative residual it is just a missing sample.
    file[at + 12..at + 16].copy_from_slice(&(-1.0f32).to_le_bytes());
    let p = C3d::from_bytes(&file).unwrap().points;
    assert_eq!(p.get(1, 1), None);
    assert!(p.get(1, 0).is_some());
}

#[test]
fn errors_name_the_file() {
    let path = std::env::temp_dir().join(format!("bodykit-bad-{}.c3d", std::process::id()));
    let mut file = small_file();
    file[BLOCK + 3] = 7;
    std::fs::write(&path, &file).unwrap();
    let message = C3d::read(&path).unwrap_err().to_string();
    std::fs::remove_file(&path).unwrap();
    assert!(message.contains(&path.display().to_string()), "{message}");
    assert!(message.contains("processor type 7"), "{message}");
    let missing = C3d::read("/nonexistent/walk.c3d").unwrap_err().to_string();
    assert!(missing.contains("/nonexistent/walk.c3d"), "{missing}");
}
