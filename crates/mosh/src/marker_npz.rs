//! A capture's markers as an AMASS-style `.npz`, the file `bodykit c3d export` writes:
//! `marker_data` (T, M, 3) in metres with NaN where a marker is missing, `marker_labels` (M,)
//! and `mocap_framerate`.

use std::path::Path;

use bodykit_c3d::Points;
use bodykit_io::npz::{write_npz, Compression};

/// Writes the markers of `points` to `path` atomically, or to stdout for `-`
/// ([`bodykit_io::atomic`]).
pub fn write(points: &Points, path: &Path) -> Result<(), bodykit_io::Error> {
    let (t, m) = (points.n_frames as u64, points.n_points() as u64);
    let positions: Vec<f64> = points.positions.iter().flatten().copied().collect();
    write_npz(path, Compression::Deflated, |npz| {
        npz.array("marker_data", &[t, m, 3], &positions)?;
        npz.strings("marker_labels", &[m], &points.labels)?;
        npz.array("mocap_framerate", &[], &[points.rate])
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use bodykit_c3d::C3d;
    use bodykit_io::npz::{expect_array, read_npz};

    /// The npz read back holds the file's positions (NaN where missing), labels and rate.
    #[test]
    fn markers_round_trip_through_npz() {
        let p = C3d::read(bodykit_testdata::test_data("mocap/ezc3d_BTS.c3d"))
            .unwrap()
            .points;
        let out =
            std::env::temp_dir().join(format!("bodykit-marker-npz-{}.npz", std::process::id()));
        write(&p, &out).unwrap();
        let npz = read_npz(&out).unwrap();
        std::fs::remove_file(&out).unwrap();
        let data = expect_array(&npz, "", "marker_data").unwrap();
        assert_eq!(data.shape, [p.n_frames, p.n_points(), 3]);
        let expected: Vec<f64> = p.positions.iter().flatten().copied().collect();
        assert_eq!(data.data.len(), expected.len());
        assert!(data
            .data
            .iter()
            .zip(&expected)
            .all(|(a, b)| a == b || a.is_nan() && b.is_nan()));
        assert!(
            data.data.iter().any(|v| v.is_nan()),
            "BTS has missing samples"
        );
        assert_eq!(
            npz["marker_labels"],
            bodykit_io::Field::Text(p.labels.clone())
        );
        let rate = expect_array(&npz, "", "mocap_framerate").unwrap();
        assert_eq!(rate.data, vec![p.rate]);
    }
}
