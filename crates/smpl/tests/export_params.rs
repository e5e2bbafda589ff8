//! `export::write_params`, a parameter file exported as `bodykit export` does it: one frame as
//! the forward pass's posed mesh, the whole sequence as one animated glTF at the file's (or the
//! given) rate with the body's up axis found, and errors naming the file or the option, with
//! nothing written.

mod export_support;

use std::path::Path;

use bodykit_smpl::export::{write_params, Axis, ExportError, Exported, ParamsExport, Up};
use bodykit_smpl::{Model, Params};

use export_support::{scratch, TestMotion};

/// `motion` as a parameter file's contents (the same betas every frame).
fn params((betas, poses, trans): TestMotion, framerate: Option<f64>) -> Params {
    let frames = trans.len();
    Params {
        num_betas: betas.len(),
        betas: betas.repeat(frames),
        pose_dim: 72,
        poses,
        trans,
        framerate,
        source: "motion.npz".into(),
    }
}

/// The keyframe times of the first animation of a GLB file.
fn keyframe_times(path: &Path) -> Vec<f32> {
    let (document, buffers, _) = gltf::import(path).unwrap();
    let channel = document
        .animations()
        .next()
        .unwrap()
        .channels()
        .next()
        .unwrap();
    let reader = channel.reader(|b| buffers.get(b.index()).map(|d| d.0.as_slice()));
    reader.read_inputs().unwrap().collect()
}

#[test]
fn a_frame_is_written_as_the_forward_pass_posed_mesh() {
    let model = export_support::model(4, 0.01);
    let (betas, poses, trans) = export_support::motion(3);
    let motion = params((betas.clone(), poses.clone(), trans.clone()), None);
    let tmp = scratch("params-frame");
    let path = tmp.path().join("frame.obj");
    let options = ParamsExport {
        frame: Some(2),
        ..ParamsExport::default()
    };
    let exported = write_params(&model, &motion, &path, &options).unwrap();
    let expected = export_support::posed(&model, (&betas, &poses, &trans), 2);
    assert_eq!(export_support::read_obj(&path), expected);
    let Exported::Frame {
        frame,
        vertices,
        up,
    } = exported
    else {
        panic!("one frame was asked for: {exported:?}")
    };
    assert_eq!((frame, vertices, up), (2, expected.len(), None));
}

#[test]
fn a_sequence_is_one_animation_at_the_files_rate_unless_one_is_given() {
    let model = export_support::model(4, 0.01);
    let motion = params(export_support::z_up_motion(5), Some(24.0));
    let tmp = scratch("params-animated");
    let path = tmp.path().join("motion.glb");
    let exported = write_params(&model, &motion, &path, &ParamsExport::default()).unwrap();
    let Exported::Animated {
        doc,
        frames,
        fps,
        up,
    } = exported
    else {
        panic!("five frames to a GLB animate: {exported:?}")
    };
    assert_eq!(
        (frames, fps, up.0),
        (5, 24.0, Axis::Z),
        "the body stands along +z"
    );
    assert_eq!(std::fs::read(&path).unwrap(), doc.to_glb().unwrap());
    let expected: Vec<f32> = (0..5).map(|t| (t as f64 / 24.0) as f32).collect();
    assert_eq!(keyframe_times(&path), expected);
    let given = ParamsExport {
        fps: Some(10.0),
        up: Up::Given(Axis::Y),
        ..ParamsExport::default()
    };
    let Exported::Animated { fps, up, .. } = write_params(&model, &motion, &path, &given).unwrap()
    else {
        panic!("five frames to a GLB animate")
    };
    assert_eq!((fps, up), (10.0, (Axis::Y, "given")));
    assert_eq!(keyframe_times(&path)[1], 0.1);
}

#[test]
fn bad_requests_are_errors_naming_the_file_or_option_and_write_nothing() {
    let model = export_support::model(4, 0.0);
    let tmp = scratch("params-bad");
    let (glb, fbx) = (tmp.path().join("x.glb"), tmp.path().join("x.fbx"));
    let mut two_subjects = params(export_support::motion(2), None);
    two_subjects.betas[10] += 0.5; // frame 1's first beta
    let frame = |t| ParamsExport {
        frame: Some(t),
        ..ParamsExport::default()
    };
    let cases: [(Params, &Path, ParamsExport, &str); 4] = [
        (
            params(export_support::motion(0), None),
            &glb,
            ParamsExport::default(),
            "motion.npz: no frames to export",
        ),
        (
            params(export_support::motion(3), None),
            &glb,
            frame(3),
            "frame 3: motion.npz has 3 frames",
        ),
        (
            two_subjects,
            &glb,
            ParamsExport::default(),
            "motion.npz: betas of frame 1 differ from frame 0",
        ),
        (
            params(export_support::motion(2), None),
            &fbx,
            ParamsExport::default(),
            "unknown output format",
        ),
    ];
    for (motion, path, options, needle) in cases {
        let err = write_params(&model, &motion, path, &options).unwrap_err();
        assert!(
            err.to_string().contains(needle),
            "expected `{needle}` in: {err}"
        );
        assert_eq!(std::fs::read_dir(tmp.path()).unwrap().count(), 0, "{err}");
    }
    // A one-frame file is posed first: writing it fails, for want of a format.
    let one = params(export_support::motion(1), None);
    let err = write_params(&model, &one, &fbx, &ParamsExport::default()).unwrap_err();
    assert_eq!(err.to_string(), format!("writing {}", fbx.display()));
    let ExportError::Writing { source, .. } = err else {
        panic!("{err}")
    };
    assert!(matches!(*source, ExportError::UnknownFormat(_)), "{source}");
    assert_eq!(std::fs::read_dir(tmp.path()).unwrap().count(), 0);
}

#[test]
fn a_body_without_an_up_direction_asks_for_the_up_option() {
    // Every joint regressed onto the root: no pelvis-to-head direction tells the body's up.
    let mut model: Model = export_support::model(4, 0.0);
    model.j_regressor = vec![model.j_regressor[0].clone(); model.num_joints()];
    let motion = params(export_support::motion(2), None);
    let tmp = scratch("params-up");
    let err = write_params(
        &model,
        &motion,
        &tmp.path().join("x.glb"),
        &ParamsExport::default(),
    )
    .unwrap_err();
    assert_eq!(err.to_string(), "inferring the up axis (give `up`)");
    let ExportError::UpAxis(source) = &err else {
        panic!("{err}")
    };
    assert!(source.to_string().contains("averages to zero"), "{source}");
    let given = ParamsExport {
        up: Up::Given(Axis::Y),
        ..ParamsExport::default()
    };
    let path = tmp.path().join("y.glb");
    write_params(&model, &motion, &path, &given).unwrap();
    assert!(path.exists());
}
