//! Motions the glTF export refuses, each with an error naming what is wrong: too few pose
//! values, no frames, a bad frame rate, a non-finite value, more betas than the model has; and
//! an unknown output format.

mod export_support;

use bodykit_smpl::export::{ExportError, GltfDocument, GltfOptions, Motion};

use export_support::{scratch, FPS};

#[test]
fn bad_motions_are_errors() {
    let model = export_support::model(4, 0.0);
    let (betas, poses, trans) = export_support::motion(2);
    let good = Motion {
        betas: &betas,
        poses: &poses,
        trans: &trans,
        fps: FPS,
    };
    let nan_pose = {
        let mut p = poses.clone();
        p[100] = f64::NAN;
        p
    };
    let too_many_betas = bodykit_smpl::Betas::zeros(11);
    let cases: Vec<(Motion, &str)> = vec![
        (
            Motion {
                poses: &poses[..143],
                ..good
            },
            "poses",
        ),
        (
            Motion {
                trans: &[],
                poses: &[],
                ..good
            },
            "no frames",
        ),
        (Motion { fps: 0.0, ..good }, "fps"),
        (
            Motion {
                fps: f64::NAN,
                ..good
            },
            "fps",
        ),
        (
            Motion {
                poses: &nan_pose,
                ..good
            },
            "value 100",
        ),
        (
            Motion {
                betas: &too_many_betas,
                ..good
            },
            "betas",
        ),
    ];
    for (motion, needle) in cases {
        let err = GltfDocument::animated(&model, &motion, &GltfOptions::default()).unwrap_err();
        assert!(
            err.to_string().contains(needle),
            "expected `{needle}` in: {err}"
        );
    }
    let err = GltfDocument::animated(&model, &good, &GltfOptions::default())
        .unwrap()
        .write(&scratch("bad").path().join("x.fbx"))
        .unwrap_err();
    assert!(matches!(err, ExportError::UnknownFormat(_)));
}
