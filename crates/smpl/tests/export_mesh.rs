//! Static meshes: OBJ and binary PLY export round trips through independent readers (`tobj`,
//! and a PLY parser written here from the format spec), atomicity, bad input, and the static
//! glTF of one posed frame read back with the `gltf` crate.

mod export_support;

use bodykit_smpl::BodyParams;
use std::fs;
use std::path::Path;

use bodykit_smpl::export::{self, ExportError};
use bodykit_smpl::Skinning;
use glam::DVec3;

use export_support::scratch;

/// A posed body: vertices far from the origin in every axis and a non-trivial face list.
fn posed_body() -> (Vec<DVec3>, Vec<[u32; 3]>) {
    let model = export_support::model(4, 0.01);
    let (betas, poses, trans) = export_support::motion(3);
    let out = model
        .forward(
            &BodyParams::new(betas.to_vec(), poses[144..216].to_vec(), trans[2]),
            Skinning::Lbs,
        )
        .unwrap();
    (out.vertices, model.faces)
}

/// Only `expected` remains in `dir`: no temporary file was left behind.
fn assert_only(dir: &Path, expected: &[&str]) {
    let mut names: Vec<String> = fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, expected);
}

#[test]
fn obj_round_trips_through_tobj() {
    let (vertices, faces) = posed_body();
    let tmp = scratch("obj");
    let dir = tmp.path();
    let path = dir.join("body.obj");
    export::obj::write(&path, &vertices, &faces).unwrap();
    let (models, _) = tobj::load_obj(
        &path,
        &tobj::LoadOptions {
            triangulate: false,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(models.len(), 1);
    let mesh = &models[0].mesh;
    // tobj renumbers vertices in order of first use, so compare the corners of each face.
    assert_eq!(mesh.indices.len(), 3 * faces.len());
    assert_eq!(mesh.positions.len(), 3 * vertices.len());
    for (corners, face) in mesh.indices.chunks_exact(3).zip(&faces) {
        for (&read_index, &index) in corners.iter().zip(face) {
            let read = &mesh.positions[3 * read_index as usize..][..3];
            let v = vertices[index as usize];
            for c in 0..3 {
                // tobj parses into f32; the file holds the exact f64 decimal.
                assert!(
                    (f64::from(read[c]) - v[c]).abs() <= 1e-7 * v[c].abs().max(1.0),
                    "{read:?} vs {v:?}"
                );
            }
        }
    }
    assert_only(dir, &["body.obj"]);
}

#[test]
fn obj_keeps_full_f64_precision() {
    let vertices = vec![
        DVec3::new(0.1, -1.0 / 3.0, 1e-17),
        DVec3::new(12345.678901234567, 2.0, -0.0),
        DVec3::ONE,
    ];
    let tmp = scratch("obj-precision");
    let dir = tmp.path();
    let path = dir.join("tri.obj");
    export::obj::write(&path, &vertices, &[[0, 1, 2]]).unwrap();
    let text = fs::read_to_string(&path).unwrap();
    let read: Vec<DVec3> = text
        .lines()
        .filter_map(|l| l.strip_prefix("v "))
        .map(|l| {
            let x: Vec<f64> = l.split_whitespace().map(|s| s.parse().unwrap()).collect();
            DVec3::from_slice(&x)
        })
        .collect();
    assert_eq!(read, vertices);
}

/// Minimal binary little-endian PLY reader for `float x,y,z` vertices and `uchar int` lists.
fn read_ply(bytes: &[u8]) -> (Vec<[f32; 3]>, Vec<[i32; 3]>) {
    let end = b"end_header\n";
    let header_len = bytes.windows(end.len()).position(|w| w == end).unwrap() + end.len();
    let header = std::str::from_utf8(&bytes[..header_len]).unwrap();
    let mut lines = header.lines();
    assert_eq!(lines.next(), Some("ply"));
    assert_eq!(lines.next(), Some("format binary_little_endian 1.0"));
    let count = |element: &str| -> usize {
        header
            .lines()
            .find_map(|l| l.strip_prefix(&format!("element {element} ")))
            .unwrap()
            .parse()
            .unwrap()
    };
    let props: Vec<&str> = header
        .lines()
        .filter(|l| l.starts_with("property"))
        .collect();
    assert_eq!(
        props,
        [
            "property float x",
            "property float y",
            "property float z",
            "property list uchar int vertex_indices"
        ]
    );
    let (nv, nf) = (count("vertex"), count("face"));
    let mut body = &bytes[header_len..];
    let mut take = |n: usize| {
        let (head, rest) = body.split_at(n);
        body = rest;
        head
    };
    let vertices = (0..nv)
        .map(|_| [0, 1, 2].map(|_| f32::from_le_bytes(take(4).try_into().unwrap())))
        .collect();
    let faces = (0..nf)
        .map(|_| {
            assert_eq!(take(1), [3]);
            [0, 1, 2].map(|_| i32::from_le_bytes(take(4).try_into().unwrap()))
        })
        .collect();
    assert!(body.is_empty(), "{} trailing bytes", body.len());
    (vertices, faces)
}

#[test]
fn ply_round_trips() {
    let (vertices, faces) = posed_body();
    let tmp = scratch("ply");
    let dir = tmp.path();
    let path = dir.join("body.ply");
    export::ply::write(&path, &vertices, &faces).unwrap();
    let (read_v, read_f) = read_ply(&fs::read(&path).unwrap());
    let expected_v: Vec<[f32; 3]> = vertices.iter().map(|v| v.as_vec3().into()).collect();
    assert_eq!(read_v, expected_v);
    let expected_f: Vec<[i32; 3]> = faces.iter().map(|f| f.map(|i| i as i32)).collect();
    assert_eq!(read_f, expected_f);
    assert_only(dir, &["body.ply"]);
}

#[test]
fn write_mesh_dispatches_on_extension_and_overwrites() {
    let (vertices, faces) = posed_body();
    let tmp = scratch("dispatch");
    let dir = tmp.path();
    let ply = dir.join("a.PLY");
    fs::write(&ply, b"old content").unwrap();
    export::write_mesh(&ply, &vertices, &faces).unwrap();
    assert_eq!(read_ply(&fs::read(&ply).unwrap()).0.len(), vertices.len());
    export::write_mesh(&dir.join("a.obj"), &vertices, &faces).unwrap();
    assert!(fs::read_to_string(dir.join("a.obj"))
        .unwrap()
        .contains("\nf "));
    let err = export::write_mesh(&dir.join("a.stl"), &vertices, &faces).unwrap_err();
    assert!(matches!(err, ExportError::UnknownFormat(_)), "{err}");
    assert_only(dir, &["a.PLY", "a.obj"]);
}

#[test]
fn bad_meshes_are_errors_and_write_nothing() {
    let tmp = scratch("bad");
    let dir = tmp.path();
    let tri = vec![DVec3::ZERO, DVec3::X, DVec3::Y];
    for path in [dir.join("x.obj"), dir.join("x.ply")] {
        let err = export::write_mesh(&path, &tri, &[[0, 1, 3]]).unwrap_err();
        assert!(err.to_string().contains("face 0"), "{err}");
        let nan = vec![DVec3::ZERO, DVec3::new(f64::NAN, 0.0, 0.0), DVec3::Y];
        let err = export::write_mesh(&path, &nan, &[[0, 1, 2]]).unwrap_err();
        assert!(err.to_string().contains("vertex 1"), "{err}");
    }
    let err = export::write_mesh(&dir.join("missing/x.obj"), &tri, &[[0, 1, 2]]).unwrap_err();
    assert!(
        matches!(err, ExportError::Write(bodykit_io::Error::Io { .. }))
            && err.to_string().contains("missing"),
        "{err}"
    );
    assert_only(dir, &[]);
}

#[test]
fn static_mesh_holds_the_posed_frame_only() {
    let model = export_support::model(4, 0.01);
    let (betas, poses, trans) = export_support::motion(1);
    let out = model
        .forward(
            &BodyParams::new(betas.to_vec(), poses.to_vec(), trans[0]),
            Skinning::Lbs,
        )
        .unwrap();
    let tmp = scratch("static");
    let dir = tmp.path();
    export::write_mesh(&dir.join("frame.glb"), &out.vertices, &model.faces).unwrap();
    let gltf = gltf::Gltf::open(dir.join("frame.glb")).unwrap();
    let blob = gltf.blob.clone().unwrap();
    assert_eq!(
        (
            gltf.skins().len(),
            gltf.animations().len(),
            gltf.nodes().len()
        ),
        (0, 0, 1)
    );
    let primitive = gltf.meshes().next().unwrap().primitives().next().unwrap();
    let reader = primitive.reader(|_| Some(&blob));
    let positions: Vec<[f32; 3]> = reader.read_positions().unwrap().collect();
    let expected: Vec<[f32; 3]> = out
        .vertices
        .iter()
        .map(|v| v.as_vec3().to_array())
        .collect();
    assert_eq!(positions, expected);
    let indices: Vec<u32> = reader.read_indices().unwrap().into_u32().collect();
    assert_eq!(
        indices,
        model.faces.iter().flatten().copied().collect::<Vec<_>>()
    );
}
