//! The benchmark's evaluation: the truth as its own fit scores zero, a perturbed truth scores
//! what measuring and comparing the perturbed shape directly gives, and a folder without a fit
//! is reported missing.

use std::path::Path;

use bodykit_dr::CpuRasterizer;
use bodykit_io::npz::{read_npz, write_f32_npz};
use bodykit_rgbd::benchmark::{evaluate, subject_dir, write_subject, FIT_SECONDS};
use bodykit_rgbd::synth;
use bodykit_smpl::measure::measure_shape;
use bodykit_smpl::{Model, Params};

/// Writes `params` (one β row, per-view poses and trans) as a FIT.npz.
fn write_fit(path: &Path, betas: &[f64], truth: &Params, offset: [f64; 3]) {
    let f = |v: &[f64]| v.iter().map(|&x| x as f32).collect::<Vec<f32>>();
    let views = truth.num_bodies() as u64;
    let trans = bodykit_smpl::points::flat(&truth.trans);
    write_f32_npz(
        path,
        &[
            ("betas", &[betas.len() as u64][..], &f(betas)),
            (
                "poses",
                &[views, truth.pose_dim as u64][..],
                &f(&truth.poses),
            ),
            ("trans", &[views, 3][..], &f(trans)),
            ("color_offset", &[3][..], &f(&offset)),
        ],
    )
    .unwrap();
}

/// The truth as its own fit scores zero; a perturbed truth scores what measuring and
/// comparing the perturbed shape directly gives; a folder without a fit is reported missing.
#[test]
fn evaluation_of_truth_and_perturbed_truth() {
    let model = Model::load("default").unwrap();
    let dir = tempfile::tempdir().unwrap();
    for i in 0..3 {
        let d = subject_dir(dir.path(), i);
        write_subject(
            &model,
            Box::new(CpuRasterizer::default()),
            10 + i as u64,
            &d,
        )
        .unwrap();
    }
    let truth_of = |i: usize| {
        let d = subject_dir(dir.path(), i);
        let fields = read_npz(&d.join(synth::TRUTH_NPZ)).unwrap();
        let offset = fields["color_offset"].clone();
        let offset = match offset {
            bodykit_io::array::Field::Array(a) => [a.data[0], a.data[1], a.data[2]],
            _ => panic!("color_offset"),
        };
        (Params::from_fields(&fields, "truth").unwrap(), offset, d)
    };
    let (t0, o0, d0) = truth_of(0);
    write_fit(&d0.join("FIT.npz"), &t0.betas[..t0.num_betas], &t0, o0);
    let (t1, o1, d1) = truth_of(1);
    let mut betas = t1.betas[..t1.num_betas].to_vec();
    betas[0] += 0.3;
    betas[2] -= 0.2;
    write_fit(
        &d1.join("FIT.npz"),
        &betas,
        &t1,
        [o1[0] + 0.003, o1[1], o1[2] - 0.004],
    );
    std::fs::write(d1.join(FIT_SECONDS), "12.5\n").unwrap();

    let report = evaluate(&model, dir.path(), "FIT.npz").unwrap();
    assert_eq!(report.missing, ["subject_02"]);
    let [r0, r1] = &report.subjects[..] else {
        panic!("{report:?}")
    };
    assert!(r0.shape_v2v_mm < 1e-3 && r0.posed_v2v_mm < 1e-3, "{r0:?}");
    assert!(r0.color_offset_mm.unwrap() < 1e-3);
    for (a, b) in r0.fit.values().iter().zip(r0.truth.values()) {
        assert!((a - b).abs() < 1e-9);
    }
    assert!(r1.shape_v2v_mm > 1.0 && r1.posed_v2v_mm > 1.0, "{r1:?}");
    assert!((r1.color_offset_mm.unwrap() - 5.0).abs() < 1e-3);
    assert_eq!(r1.fit_s, Some(12.5));
    // FIT.npz holds f32
    let want = measure_shape(&model, &betas.as_slice().into()).unwrap();
    for (a, b) in r1.fit.values().iter().zip(want.values()) {
        assert!((a - b).abs() < 1e-5, "{:?} vs {want:?}", r1.fit);
    }
    let height_rmse = ((r1.fit.height - r1.truth.height).powi(2) / 2.0).sqrt();
    assert!((report.rmse_cm[0].1 - height_rmse).abs() < 1e-9);
    assert!(height_rmse > 0.5, "{height_rmse}");
    let table = report.table();
    assert!(
        table.contains("subject_01") && table.contains("no fit in: subject_02"),
        "{table}"
    );
}
