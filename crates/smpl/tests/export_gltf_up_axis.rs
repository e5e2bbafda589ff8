//! The up axis of an exported motion's world: a Z-up motion is written standing along glTF's
//! +Y (the skeleton under a `y_up` root node, vertices the closed-form turn of the forward
//! pass), and every signed axis parses, prints and turns to +Y.

mod export_support;
mod skinned_gltf;

use bodykit_smpl::export::{self, GltfDocument, GltfOptions, Motion};
use glam::DVec3;

use export_support::{FPS, FRAMES};
use skinned_gltf::{max_deviation, Skinned};

#[test]
fn z_up_motion_is_written_standing_along_gltf_y() {
    let model = export_support::model(4, 0.01);
    let (betas, poses, trans) = export_support::z_up_motion(FRAMES);
    let motion = Motion {
        betas: &betas,
        poses: &poses,
        trans: &trans,
        fps: FPS,
    };
    assert_eq!(
        export::Axis::of_body(&model, &motion).unwrap(),
        export::Axis::Z
    );
    assert!(export::up::body_up(&model, &motion).unwrap().z > 0.5);
    let options = GltfOptions {
        up: export::Axis::Z,
        ..GltfOptions::default()
    };
    let doc = GltfDocument::animated(&model, &motion, &options).unwrap();
    let gltf = gltf::Gltf::from_slice(&doc.to_glb().unwrap()).unwrap();
    let skinned = Skinned::read(&gltf.document, &[gltf.blob.clone().unwrap()]);
    // The skinned mesh node stays an untransformed scene root; the skeleton hangs under y_up.
    let scene: Vec<usize> = gltf
        .scenes()
        .next()
        .unwrap()
        .nodes()
        .map(|n| n.index())
        .collect();
    assert_eq!(scene.len(), 2);
    assert!(scene.contains(&skinned.mesh_node));
    assert_eq!(skinned.parents[skinned.mesh_node], None);
    let y_up = gltf.nodes().find(|n| n.name() == Some("y_up")).unwrap();
    assert!(scene.contains(&y_up.index()));
    assert_eq!(skinned.parents[skinned.joints[0]], Some(y_up.index()));
    let (head, foot) = (export_support::HEAD_VERTEX, export_support::FOOT_VERTEX);
    for t in 0..FRAMES {
        let capture = export_support::posed(&model, (&betas, &poses, &trans), t);
        // Z-up to Y-up by the closed form (x, y, z) -> (x, z, -y).
        let expected: Vec<DVec3> = capture.iter().map(|p| DVec3::new(p.x, p.z, -p.y)).collect();
        let got = skinned.evaluate(t);
        let deviation = max_deviation(&got, &expected);
        assert!(deviation < 1e-5, "frame {t}: {deviation} m from R·forward");
        assert!(
            got[head][1] - got[foot][1] > 1.0,
            "frame {t}: the body stands along +y"
        );
    }
}

#[test]
fn every_axis_turns_to_y_and_parses_back() {
    for text in ["x", "y", "z", "-x", "-y", "-z"] {
        let axis: export::Axis = text.parse().unwrap();
        assert_eq!(axis.to_string().trim_start_matches('+'), text);
        assert_eq!(export::Axis::nearest(axis.vector()), Some(axis));
        let turned = axis.to_y_up() * axis.vector();
        assert!(turned.abs_diff_eq(DVec3::Y, 1e-15), "{text}: {turned}");
    }
    assert_eq!("+Z".parse::<export::Axis>().unwrap(), export::Axis::Z);
    assert!("up".parse::<export::Axis>().unwrap_err().contains("\"up\""));
    // A capture's POINT:Y_SCREEN gives the axis, the body the sign: Qualisys writes -Z for a
    // Z-up world.
    let qualisys: export::Axis = "-Z".parse().unwrap();
    let standing = DVec3::new(0.1, -0.2, 0.9);
    assert_eq!(qualisys.signed_along(standing), export::Axis::Z);
    assert_eq!(export::Axis::Z.signed_along(-standing).to_string(), "-z");
    assert_eq!(qualisys.signed_along(DVec3::X), qualisys);
    // +Z is turned the way Blender's glTF importer turns back: (x, y, z) -> (x, z, -y).
    let q = export::Axis::Z.to_y_up();
    assert!((q * DVec3::new(1.0, 2.0, 3.0)).abs_diff_eq(DVec3::new(1.0, 3.0, -2.0), 1e-15));
}
