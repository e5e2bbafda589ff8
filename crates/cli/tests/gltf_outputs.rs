//! The glTF files the CLI writes, read back from the GLB container: `bodykit export` of a
//! one-frame file is a static mesh (the OBJ's vertices, no skin or animation), `--up` puts
//! the world's up axis on glTF's +Y, and `bodykit demo`'s Z-up MoSh capture gets a `y_up`
//! root node above its skeleton. (The skinned result itself is checked against the forward
//! pass by bodykit-smpl's export tests and, in Blender and three.js, by its gltf_check.)

use std::path::Path;
use std::process::Command;

use bodykit_io::npz::write_f32_npz;
use serde_json::Value;

/// Runs `bodykit ARGS`, asserting success; returns stdout and stderr together.
fn bodykit(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_bodykit"))
        .args(args)
        .output()
        .expect("bodykit starts");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.status.success(), "bodykit {args:?} failed:\n{text}");
    text
}

/// A GLB file split into its JSON and binary chunks.
struct Glb {
    json: Value,
    bin: Vec<u8>,
}

impl Glb {
    fn read(path: &Path) -> Glb {
        let bytes = std::fs::read(path).unwrap();
        let word = |at: usize| u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap()) as usize;
        assert_eq!(&bytes[..4], b"glTF");
        assert_eq!(word(8), bytes.len());
        let json_len = word(12);
        let json = serde_json::from_slice(&bytes[20..20 + json_len]).unwrap();
        let bin_at = 20 + json_len;
        let bin = bytes[bin_at + 8..bin_at + 8 + word(bin_at)].to_vec();
        Glb { json, bin }
    }

    /// The f32 VEC3 values of a dense accessor.
    fn vec3s(&self, accessor: usize) -> Vec<[f32; 3]> {
        let a = &self.json["accessors"][accessor];
        let view = &self.json["bufferViews"][a["bufferView"].as_u64().unwrap() as usize];
        let start =
            view["byteOffset"].as_u64().unwrap_or(0) + a["byteOffset"].as_u64().unwrap_or(0);
        let count = a["count"].as_u64().unwrap() as usize;
        self.bin[start as usize..start as usize + 12 * count]
            .chunks_exact(12)
            .map(|b| [0, 4, 8].map(|o| f32::from_le_bytes(b[o..o + 4].try_into().unwrap())))
            .collect()
    }

    /// The nodes of the default scene.
    fn scene_nodes(&self) -> Vec<&Value> {
        let scene = &self.json["scenes"][self.json["scene"].as_u64().unwrap_or(0) as usize];
        scene["nodes"]
            .as_array()
            .unwrap()
            .iter()
            .map(|i| &self.json["nodes"][i.as_u64().unwrap() as usize])
            .collect()
    }
}

/// The vertices of an OBJ file bodykit wrote.
fn obj_vertices(path: &Path) -> Vec<[f64; 3]> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .filter_map(|l| l.strip_prefix("v "))
        .map(|l| {
            let c: Vec<f64> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
            [c[0], c[1], c[2]]
        })
        .collect()
}

/// A parameter file of one standing default-model body in SMPL's axes (y up), knees bent.
fn one_frame(dir: &Path) -> String {
    let mut pose = vec![0f32; 72];
    pose[3] = -0.6; // left hip flexed
    pose[12] = 0.9; // left knee bent
    pose[1] = 0.4; // turned about the vertical
    let path = dir.join("one_frame.npz");
    write_f32_npz(
        &path,
        &[
            ("betas", &[1, 10], &[0.5; 10]),
            ("poses", &[1, 72], &pose),
            ("trans", &[1, 3], &[0.1, 0.0, -0.2]),
        ],
    )
    .unwrap();
    path.to_string_lossy().into_owned()
}

#[test]
fn export_of_a_one_frame_file_is_a_static_mesh_of_the_posed_body() {
    let tmp = tempfile::tempdir().unwrap();
    let params = one_frame(tmp.path());
    let (glb, obj) = (tmp.path().join("frame.glb"), tmp.path().join("frame.obj"));
    let out = bodykit(&[
        "export",
        "--model",
        "default",
        "--params",
        &params,
        "-o",
        &glb.to_string_lossy(),
    ]);
    assert!(
        out.contains("static") && out.contains("up axis +y"),
        "{out}"
    );
    bodykit(&[
        "export",
        "--model",
        "default",
        "--params",
        &params,
        "-o",
        &obj.to_string_lossy(),
    ]);
    let file = Glb::read(&glb);
    for key in ["skins", "animations"] {
        assert!(file.json.get(key).is_none(), "a static mesh has no {key}");
    }
    let primitive = &file.json["meshes"][0]["primitives"][0];
    assert!(primitive.get("targets").is_none());
    assert_eq!(file.json["nodes"].as_array().unwrap().len(), 1);
    // SMPL's axes are already +Y up: no turn, the OBJ's vertices as they are.
    assert!(file.scene_nodes()[0].get("rotation").is_none());
    let positions = file.vec3s(primitive["attributes"]["POSITION"].as_u64().unwrap() as usize);
    let expected: Vec<[f32; 3]> = obj_vertices(&obj)
        .iter()
        .map(|v| v.map(|x| x as f32))
        .collect();
    assert_eq!(positions, expected);
    assert!(std::fs::metadata(&glb).unwrap().len() < 1_000_000);
}

#[test]
fn export_up_z_turns_the_mesh_by_a_root_node() {
    let tmp = tempfile::tempdir().unwrap();
    let params = one_frame(tmp.path());
    let glb = tmp.path().join("frame.glb");
    let out = bodykit(&[
        "export",
        "--model",
        "default",
        "--params",
        &params,
        "--up",
        "z",
        "-o",
        &glb.to_string_lossy(),
    ]);
    assert!(out.contains("up axis +z (given)"), "{out}");
    let file = Glb::read(&glb);
    let root = file.scene_nodes()[0];
    assert_eq!(root["name"], "y_up");
    let q: Vec<f64> = serde_json::from_value(root["rotation"].clone()).unwrap();
    let h = std::f64::consts::FRAC_1_SQRT_2;
    for (got, want) in q.iter().zip([-h, 0.0, 0.0, h]) {
        assert!((got - want).abs() < 1e-7, "{q:?}");
    }
    let err = Command::new(env!("CARGO_BIN_EXE_bodykit"))
        .args([
            "export", "--model", "default", "--params", &params, "--up", "w", "-o",
        ])
        .arg(&glb)
        .output()
        .unwrap();
    assert!(!err.status.success());
    assert!(String::from_utf8_lossy(&err.stderr).contains("not an axis"));
}

#[test]
fn demo_writes_its_z_up_capture_with_a_y_up_root_above_the_skeleton() {
    let tmp = tempfile::tempdir().unwrap();
    let out = bodykit(&[
        "demo",
        "--frames",
        "24",
        "--out",
        &tmp.path().to_string_lossy(),
    ]);
    assert!(
        out.contains("capture up axis +z (the body's pelvis-to-head direction)"),
        "{out}"
    );
    let file = Glb::read(&tmp.path().join("mosh.glb"));
    let roots = file.scene_nodes();
    let y_up = roots
        .iter()
        .find(|n| n["name"] == "y_up")
        .expect("a y_up root");
    let skinned = roots
        .iter()
        .find(|n| n.get("skin").is_some())
        .expect("skinned mesh at root");
    assert!(skinned.get("rotation").is_none() && skinned.get("children").is_none());
    let skeleton = file.json["skins"][0]["joints"][0].as_u64().unwrap();
    assert_eq!(y_up["children"], serde_json::json!([skeleton]));
    // The AMASS npz keeps the capture's Z-up world; exporting it finds that from the body.
    let npz = tmp.path().join("mosh.npz");
    let exported = tmp.path().join("export.glb");
    let out = bodykit(&[
        "export",
        "--model",
        "default",
        "--params",
        &npz.to_string_lossy(),
        "-o",
        &exported.to_string_lossy(),
    ]);
    assert!(
        out.contains("24 frames") && out.contains("up axis +z"),
        "{out}"
    );
    assert!(Glb::read(&exported)
        .scene_nodes()
        .iter()
        .any(|n| n["name"] == "y_up"));
    // Morph targets are sparse: no base view, most vertices left out.
    let primitive = &file.json["meshes"][0]["primitives"][0];
    let n = file.json["accessors"][primitive["attributes"]["POSITION"].as_u64().unwrap() as usize]
        ["count"]
        .as_u64()
        .unwrap();
    for target in primitive["targets"].as_array().unwrap() {
        let accessor = &file.json["accessors"][target["POSITION"].as_u64().unwrap() as usize];
        assert!(accessor.get("bufferView").is_none());
        assert!(accessor["sparse"]["count"].as_u64().unwrap() < n / 2);
    }
}
