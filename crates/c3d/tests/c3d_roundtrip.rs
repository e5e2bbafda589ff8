//! The writer and reader are inverses: random point sets written in every processor format
//! and storage read back with the same labels, kinds, rate, frame range, units, invalid
//! samples and (to the storage's precision) positions. Plus processor formats against their
//! specifications and real files re-written.

use bodykit_c3d::{write, write_bytes, C3d, PointKind, Points, Processor, Storage, WriteOptions};
use proptest::prelude::*;

const PROCESSORS: [Processor; 3] = [Processor::Intel, Processor::Dec, Processor::Mips];

fn metres_per(units: &str) -> f64 {
    match units {
        "mm" => 1e-3,
        "cm" => 1e-2,
        _ => 1.0,
    }
}

/// Integer scale making ±2.5 m fit 16-bit words in `units`.
fn integer_scale(units: &str) -> f32 {
    (2.5 / metres_per(units) / 30000.0) as f32
}

/// Asserts `back` is `orig` re-read, positions within `tol` metres.
fn assert_same(orig: &Points, back: &Points, tol: f64) {
    assert_eq!(back.labels, orig.labels);
    assert_eq!(back.descriptions, orig.descriptions);
    assert_eq!(back.kinds, orig.kinds);
    assert_eq!(back.rate, orig.rate as f32 as f64);
    assert_eq!(back.first_frame, orig.first_frame);
    assert_eq!(back.n_frames, orig.n_frames);
    assert_eq!(back.declared_frames, orig.n_frames);
    assert_eq!(back.units, orig.units);
    assert_eq!(back.positions.len(), orig.positions.len());
    for (k, (a, b)) in orig.positions.iter().zip(&back.positions).enumerate() {
        assert_eq!(a[0].is_nan(), b[0].is_nan(), "sample {k}: validity");
        if !a[0].is_nan() {
            for c in 0..3 {
                assert!(
                    (a[c] - b[c]).abs() <= tol,
                    "sample {k} axis {c}: {} vs {}",
                    a[c],
                    b[c]
                );
            }
        }
    }
}

fn arb_points() -> impl Strategy<Value = Points> {
    (
        0usize..7,
        0usize..40,
        prop::sample::select(vec!["mm", "cm", "m"]),
        1u32..2000,
        0u32..200_000,
    )
        .prop_flat_map(|(m, n, units, rate, first)| {
            let labels = prop::collection::vec("[A-Za-z][A-Za-z0-9_ ]{0,10}", m);
            let descriptions = prop::collection::vec("[a-z ]{0,20}", m);
            let angles = prop::collection::vec(any::<bool>(), m);
            let samples = prop::collection::vec(
                prop::option::weighted(0.8, prop::array::uniform3(-2.5f64..2.5)),
                m * n,
            );
            (
                Just((n, units, rate, first)),
                labels,
                descriptions,
                angles,
                samples,
            )
        })
        .prop_map(
            |((n, units, rate, first), labels, descriptions, angles, samples)| {
                // Unique labels, so that POINT:ANGLES names each angle point unambiguously.
                let labels: Vec<String> = labels
                    .iter()
                    .enumerate()
                    .map(|(i, l)| format!("{l}{i}"))
                    .collect();
                let kinds = angles
                    .iter()
                    .map(|&a| {
                        if a {
                            PointKind::Angle
                        } else {
                            PointKind::Marker
                        }
                    })
                    .collect();
                Points {
                    labels,
                    descriptions: descriptions
                        .iter()
                        .map(|d| d.trim_end().to_string())
                        .collect(),
                    kinds,
                    rate: rate as f64 / 4.0,
                    first_frame: first,
                    n_frames: n,
                    declared_frames: n,
                    units: units.to_string(),
                    positions: samples
                        .into_iter()
                        .map(|s| s.unwrap_or([f64::NAN; 3]))
                        .collect(),
                }
            },
        )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn float_points_round_trip(points in arb_points()) {
        for processor in PROCESSORS {
            let options = WriteOptions { processor, storage: Storage::Float };
            let back = C3d::from_bytes(&write_bytes(&points, &options).unwrap()).unwrap();
            prop_assert_eq!(back.processor, processor);
            // f32 in file units: relative precision 2^-24, at most 2.5 m.
            assert_same(&points, &back.points, 2.5 * 2f64.powi(-23));
        }
    }

    #[test]
    fn integer_points_round_trip(points in arb_points()) {
        let scale = integer_scale(&points.units);
        for processor in PROCESSORS {
            let options = WriteOptions { processor, storage: Storage::Integer { scale } };
            let back = C3d::from_bytes(&write_bytes(&points, &options).unwrap()).unwrap();
            // Rounded to the nearest multiple of the scale.
            let step = scale as f64 * metres_per(&points.units);
            assert_same(&points, &back.points, step / 2.0 + 1e-12);
        }
    }
}

#[test]
fn dec_floats_follow_the_vax_f_layout() {
    // VAX F: 16-bit words (low word first on disk, each little-endian), sign | 8-bit exponent
    // biased by 128 | 23-bit fraction of a mantissa in [0.5, 1).
    let vax = |hi: u16, lo: u16| {
        let (h, l) = (hi.to_le_bytes(), lo.to_le_bytes());
        Processor::Dec.f32([h[0], h[1], l[0], l[1]])
    };
    assert_eq!(vax(0x4080, 0), 1.0); // 0.5 * 2^(129-128)
    assert_eq!(vax(0x4120, 0), 2.5); // 0.625 * 2^2
    assert_eq!(vax(0xC080, 0), -1.0);
    assert_eq!(vax(0x3F80, 0), 0.25);
    assert_eq!(vax(0, 0), 0.0); // exponent 0: zero
    for v in [
        1.0f32,
        -3.75,
        1234.5678,
        1e-30,
        1e30,
        f32::MIN_POSITIVE * 8.0,
    ] {
        assert_eq!(Processor::Dec.f32(Processor::Dec.f32_bytes(v)), v, "{v}");
    }
    assert_eq!(Processor::Mips.f32(1.5f32.to_be_bytes()), 1.5);
    assert_eq!(Processor::Mips.i16([0xFF, 0xFE]), -2);
}

fn simple_points(m: usize, n: usize) -> Points {
    Points::markers(
        (0..m).map(|i| format!("M{i}")).collect(),
        120.0,
        (0..m * n)
            .map(|k| [k as f64 * 1e-3, -(k as f64) * 1e-3, 0.5])
            .collect(),
    )
}

#[test]
fn more_than_65535_frames_round_trip() {
    let points = simple_points(1, 70_000);
    let bytes = write_bytes(&points, &WriteOptions::default()).unwrap();
    let back = C3d::from_bytes(&bytes).unwrap();
    assert_eq!(back.header.last_frame, u16::MAX);
    assert_same(&points, &back.points, 1e-9 * 70.0);
}

#[test]
fn more_than_255_points_use_labels2() {
    let points = simple_points(300, 2);
    let bytes = write_bytes(&points, &WriteOptions::default()).unwrap();
    let back = C3d::from_bytes(&bytes).unwrap();
    assert!(back.parameters.get("POINT", "LABELS2").is_some());
    assert_same(&points, &back.points, 1e-9);
}

#[test]
fn real_files_survive_rewriting_in_every_format() {
    let dir = bodykit_testdata::test_data("mocap");
    let tmp = std::env::temp_dir().join(format!("bodykit-c3d-rt-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).unwrap();
    for name in [
        "cmu_85_02.c3d",
        "c3dorg_Sample04_sub_labels.c3d",
        "ezc3d_FP_Type1.c3d",
    ] {
        let orig = C3d::read(dir.join(name)).unwrap().points;
        for processor in PROCESSORS {
            let out = tmp.join(format!("{name}.{processor:?}.c3d"));
            write(
                &out,
                &orig,
                &WriteOptions {
                    processor,
                    storage: Storage::Float,
                },
            )
            .unwrap();
            assert_same(&orig, &C3d::read(&out).unwrap().points, 1e-6);
        }
    }
    std::fs::remove_dir_all(&tmp).unwrap();
}

#[test]
fn writer_refuses_what_c3d_cannot_hold() {
    let mut points = simple_points(2, 3);
    points.positions[1][2] = f64::INFINITY;
    assert!(write_bytes(&points, &WriteOptions::default()).is_err());
    let mut points = simple_points(2, 3);
    points.positions[0] = [100.0, 0.0, 0.0]; // 1e5 mm at scale 0.1 overflows 16 bits
    let integer = WriteOptions {
        processor: Processor::Intel,
        storage: Storage::Integer { scale: 0.1 },
    };
    assert!(write_bytes(&points, &integer).is_err());
    let mut points = simple_points(2, 3);
    points.positions.pop();
    assert!(write_bytes(&points, &WriteOptions::default()).is_err());
    let mut points = simple_points(1, 1);
    points.units = "furlong".into();
    assert!(write_bytes(&points, &WriteOptions::default()).is_err());
}

#[test]
fn write_refuses_to_replace_what_is_not_a_regular_file_and_leaves_no_temporary() {
    let dir = std::env::temp_dir().join(format!("bodykit-c3d-dir-{}", std::process::id()));
    let target = dir.join("not_a_file.c3d");
    std::fs::create_dir_all(&target).unwrap();
    let err = write(&target, &simple_points(2, 3), &WriteOptions::default()).unwrap_err();
    assert!(err.to_string().contains("not a regular file"), "{err}");
    assert!(target.is_dir());
    let left: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
    assert_eq!(left.len(), 1, "a temporary file was left behind");
    std::fs::remove_dir_all(&dir).unwrap();
}
