//! One entry point per file reader, shared by the `cargo fuzz` targets (`fuzz/`) and the tests
//! that replay their corpus and crash regressions in CI: any bytes give a value or an error,
//! never a panic, and a value that reads is one the rest of bodykit can use.

use bodykit_smpl::BodyParams;
use std::collections::HashMap;

use bodykit_c3d::C3d;
use bodykit_dr::camera::{CameraFile, MAX_FOCAL_PX};
use bodykit_io::{npz, Field};
use bodykit_mosh::markers::MarkerLayout;
use bodykit_smpl::{compact, layout::model_from_fields, pickle, Model, Params, Skinning};

/// A reader's entry point: it must return (or panic, which is the bug a fuzzer finds).
pub type Reader = fn(&[u8]);

/// The readers, by the name of their fuzz target and corpus folder.
pub const READERS: &[(&str, Reader)] = &[
    ("c3d", c3d),
    ("pickle", pickle),
    ("npz", npz),
    ("compact", compact),
    ("marker_layout", marker_layout),
    ("camera_json", camera_json),
];

/// C3D: a file that reads is internally consistent.
pub fn c3d(data: &[u8]) {
    if let Ok(c3d) = C3d::from_bytes(data) {
        let p = &c3d.points;
        assert_eq!(p.positions.len(), p.n_frames * p.n_points());
        assert!(p.n_frames <= p.declared_frames);
        assert_eq!(p.kinds.len(), p.n_points());
        assert_eq!(p.descriptions.len(), p.n_points());
        let _ = p.invalid_fraction_per_point();
        let _ = p.last_frame();
    }
}

/// SMPL `.pkl`: fields that parse become a model, or body parameters, or an error.
pub fn pickle(data: &[u8]) {
    if let Ok(fields) = pickle::parse_pickle(data, "fuzz.pkl") {
        model_or_params(&fields, "fuzz.pkl");
    }
}

/// smplx/AMASS `.npz` (models and motion files alike).
pub fn npz(data: &[u8]) {
    if let Ok(fields) = npz::parse_npz(data, "fuzz.npz") {
        model_or_params(&fields, "fuzz.npz");
    }
}

/// The compact `BKMODEL` format: a model that decodes validates and evaluates.
pub fn compact(data: &[u8]) {
    if let Ok(model) = compact::decode(data, "fuzz.bkmodel") {
        evaluates(&model);
    }
}

/// moshpp marker-layout JSON: a layout that parses has unique labels and bounded offsets.
pub fn marker_layout(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(layout) = MarkerLayout::from_json_str(text, "fuzz.json") {
        assert!(!layout.is_empty());
        assert_eq!(layout.markers().len(), layout.len());
        layout
            .validate("fuzz.json")
            .expect("a parsed layout validates");
        let again = MarkerLayout::from_json_str(&layout.to_json_string(), "again.json")
            .expect("a parsed layout's JSON parses again");
        assert_eq!(again.markers(), layout.markers());
    }
}

/// `CAM.json`, both layouts (one camera, as `bodykit render` takes; an RGB-D pair, as
/// `bodykit fit rgbd` does): a file that parses has sane intrinsics and writes back as itself.
pub fn camera_json(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(file) = CameraFile::from_json_str(text, "CAM.json") {
        let cameras = match &file {
            CameraFile::Single(c) => vec![c],
            CameraFile::Rgbd(r) => vec![&r.depth, &r.color],
        };
        for c in cameras {
            assert!(c.fx > 0.0 && c.fx <= MAX_FOCAL_PX && c.fy > 0.0 && c.fy <= MAX_FOCAL_PX);
            assert!(c.width > 0 && c.height > 0);
        }
        let again = CameraFile::from_json_str(&file.to_json(), "again.json")
            .expect("a parsed camera file's JSON parses again");
        assert_eq!(again, file);
    }
}

/// Fields of a model or parameter file: a model that reads evaluates; parameters read or not.
fn model_or_params(fields: &HashMap<String, Field>, file: &str) {
    if let Ok(model) = model_from_fields(fields, file) {
        evaluates(&model);
    }
    let _ = Params::from_fields(fields, file);
}

/// A model that reads passes validation and poses at zero parameters without a panic.
fn evaluates(model: &Model) {
    model.validate().expect("a model that reads validates");
    if model.num_vertices() * model.num_joints() <= 1 << 20 {
        let pose = vec![0.0; 3 * model.num_joints()];
        let _ = model.forward(
            &BodyParams::new([], pose.to_vec(), glam::DVec3::ZERO),
            Skinning::Lbs,
        );
    }
}
