//! glTF 2.0 documents of a body: a skinned, animated subject or one static mesh.
//!
//! The animated document holds the subject's rest mesh T̄ + B_S(β) as the bind pose, one node
//! per joint whose rest transform is that bind pose (translation J_k − J_parent, no rotation;
//! inverse bind matrices = inverse global rest transforms), ≤ 4 skin influences per vertex,
//! the pose blend shapes as morph targets ([`PoseTargets`]), and one animation whose keyframes
//! are the frames: per-joint rotations exp(θ_k) as quaternions, the root translation J_0 + t,
//! and the morph weights reproducing B_P(θ_t). The skinned mesh node sits at the scene root
//! without a transform, as the spec asks. Between keyframes viewers interpolate.
//!
//! glTF is +Y up. A motion in a world with another up axis (a Z-up capture) keeps its
//! coordinates, and a root node `y_up` above the skeleton (or the static mesh) carries the
//! rotation to +Y ([`Axis::to_y_up`]): the skinned result stays exact, and viewers show the
//! body standing. Morph targets are sparse accessors holding only the vertices they move
//! (dense where that is smaller).

use std::collections::BTreeMap;

use glam::{DQuat, DVec3};
use gltf_json as json;
use json::animation::{Interpolation, Property};
use json::buffer::Target;
use json::mesh::{Mode, Semantic};
use json::validation::{Checked::Valid, USize64};

use super::accessors::{Bounds, BufferBuilder};
use super::pose_targets::PoseTargets;
use super::skin::Skin;
use super::up::Axis;
use super::{check_faces, check_vertices, ExportError, Motion};
use crate::Model;

/// Choices for an animated export.
#[derive(Debug, Clone)]
pub struct GltfOptions {
    /// Write the pose blend shapes as morph targets (the default). Without them the file is
    /// much smaller, and viewers show plain LBS without pose correctives.
    pub pose_correctives: bool,
    /// The up axis of the motion's world, turned to glTF's +Y by a root node (default +Y:
    /// no turn).
    pub up: Axis,
}

impl Default for GltfOptions {
    fn default() -> Self {
        GltfOptions {
            pose_correctives: true,
            up: Axis::Y,
        }
    }
}

/// A glTF asset in memory: the JSON document and its one binary buffer.
#[derive(Debug, Clone)]
pub struct GltfDocument {
    pub(crate) root: json::Root,
    pub(crate) bin: Vec<u8>,
    /// Largest skin weight cut by the 4-influence limit (0 for a static mesh).
    max_dropped_weight: f64,
}

impl GltfDocument {
    /// The skinned, animated subject of `motion` (see the module docs).
    pub fn animated(
        model: &Model,
        motion: &Motion,
        options: &GltfOptions,
    ) -> Result<GltfDocument, ExportError> {
        let k = model.num_joints();
        motion.validate(k)?;
        let skin = Skin::new(model, motion.betas)?;
        let targets = match options.pose_correctives {
            true => PoseTargets::new(model),
            false => PoseTargets { targets: vec![] },
        };
        let mut root = new_root();
        let mut buf = BufferBuilder {
            root: &mut root,
            bin: Vec::new(),
        };
        let primitive = skinned_primitive(&mut buf, model, &skin, &targets);
        let ibm = buf.push(
            &inverse_bind_matrices(&skin.rest_joints),
            None,
            Bounds::Without,
        );
        let samplers = animation_samplers(&mut buf, model, motion, &skin, &targets)?;
        let bin = buf.bin;

        for j in 0..k {
            let offset = match model.parents[j] {
                None => skin.rest_joints[j],
                Some(p) => skin.rest_joints[j] - skin.rest_joints[p],
            };
            let children: Vec<_> = (0..k)
                .filter(|&c| model.parents[c] == Some(j))
                .map(|c| json::Index::new(c as u32))
                .collect();
            root.push(json::Node {
                name: Some(model.joint_names[j].clone()),
                translation: Some(to_f32(offset)),
                children: (!children.is_empty()).then_some(children),
                ..Default::default()
            });
        }
        let morph_names = targets.names(model);
        let mesh = root.push(json::Mesh {
            extensions: None,
            extras: target_names_extras(&morph_names)?,
            name: Some("body".into()),
            primitives: vec![primitive],
            weights: (!targets.is_empty()).then(|| vec![0.0; targets.len()]),
        });
        let skin_index = root.push(json::Skin {
            extensions: None,
            extras: Default::default(),
            inverse_bind_matrices: Some(ibm),
            joints: (0..k as u32).map(json::Index::new).collect(),
            name: Some("skeleton".into()),
            skeleton: Some(json::Index::new(0)),
        });
        let mesh_node = root.push(json::Node {
            name: Some("body".into()),
            mesh: Some(mesh),
            skin: Some(skin_index),
            ..Default::default()
        });
        push_animation(&mut root, samplers, mesh_node);
        let skeleton = turned_up(&mut root, json::Index::new(0), options.up);
        finish(&mut root, vec![mesh_node, skeleton], bin.len());
        Ok(GltfDocument {
            root,
            bin,
            max_dropped_weight: skin.max_dropped_weight,
        })
    }

    /// One static triangle mesh (a posed frame or a rest mesh) without skin or animation, in
    /// a world whose up axis is `up`.
    pub fn static_mesh(
        vertices: &[DVec3],
        faces: &[[u32; 3]],
        up: Axis,
    ) -> Result<GltfDocument, ExportError> {
        if vertices.is_empty() {
            return Err(ExportError::input("vertices", "the mesh has no vertices"));
        }
        check_vertices(vertices)?;
        check_faces(vertices.len(), faces)?;
        let mut root = new_root();
        let mut buf = BufferBuilder {
            root: &mut root,
            bin: Vec::new(),
        };
        let positions: Vec<[f32; 3]> = vertices.iter().map(|&v| to_f32(v)).collect();
        let position = buf.push(&positions, Some(Target::ArrayBuffer), Bounds::With);
        let indices = push_indices(&mut buf, faces);
        let bin = buf.bin;
        let mesh = root.push(json::Mesh {
            extensions: None,
            extras: Default::default(),
            name: Some("body".into()),
            primitives: vec![primitive(
                BTreeMap::from([(Valid(Semantic::Positions), position)]),
                indices,
                None,
            )],
            weights: None,
        });
        let node = root.push(json::Node {
            name: Some("body".into()),
            mesh: Some(mesh),
            ..Default::default()
        });
        let node = turned_up(&mut root, node, up);
        finish(&mut root, vec![node], bin.len());
        Ok(GltfDocument {
            root,
            bin,
            max_dropped_weight: 0.0,
        })
    }

    /// The JSON part of the asset.
    pub fn json(&self) -> &json::Root {
        &self.root
    }

    /// Number of morph targets (pose-corrective halves) on the body mesh.
    pub fn num_morph_targets(&self) -> usize {
        self.root.meshes[0].primitives[0]
            .targets
            .as_ref()
            .map_or(0, Vec::len)
    }

    /// Largest blend weight the 4-influence skin limit dropped (see [`Skin`]).
    pub fn max_dropped_weight(&self) -> f64 {
        self.max_dropped_weight
    }

    /// The binary buffer the JSON's buffer 0 refers to.
    pub fn bin(&self) -> &[u8] {
        &self.bin
    }
}

/// An empty document naming its generator.
fn new_root() -> json::Root {
    json::Root {
        asset: json::Asset {
            generator: Some(format!("bodykit {}", env!("CARGO_PKG_VERSION"))),
            ..Default::default()
        },
        ..Default::default()
    }
}

/// Adds the default scene over `nodes` and the one buffer of `byte_length` bytes.
fn finish(root: &mut json::Root, nodes: Vec<json::Index<json::Node>>, byte_length: usize) {
    root.push(json::Buffer {
        byte_length: USize64::from(byte_length),
        name: None,
        uri: None,
        extensions: None,
        extras: Default::default(),
    });
    let scene = root.push(json::Scene {
        extensions: None,
        extras: Default::default(),
        name: None,
        nodes,
    });
    root.scene = Some(scene);
}

/// The node to put at the scene root for `content` in a world whose up axis is `up`:
/// `content` itself for +Y, else a new `y_up` node above it rotating `up` to +Y.
fn turned_up(
    root: &mut json::Root,
    content: json::Index<json::Node>,
    up: Axis,
) -> json::Index<json::Node> {
    if up == Axis::Y {
        return content;
    }
    let q = up.to_y_up();
    root.push(json::Node {
        name: Some("y_up".into()),
        rotation: Some(json::scene::UnitQuaternion(
            [q.x, q.y, q.z, q.w].map(|c| c as f32),
        )),
        children: Some(vec![content]),
        ..Default::default()
    })
}

/// A triangle primitive over `attributes`, `indices` and optional morph `targets`.
fn primitive(
    attributes: BTreeMap<json::validation::Checked<Semantic>, json::Index<json::Accessor>>,
    indices: json::Index<json::Accessor>,
    targets: Option<Vec<json::mesh::MorphTarget>>,
) -> json::mesh::Primitive {
    json::mesh::Primitive {
        attributes,
        extensions: None,
        extras: Default::default(),
        indices: Some(indices),
        material: None,
        mode: Valid(Mode::Triangles),
        targets,
    }
}

/// The rest mesh with skin attributes and pose-corrective morph targets.
fn skinned_primitive(
    buf: &mut BufferBuilder,
    model: &Model,
    skin: &Skin,
    targets: &PoseTargets,
) -> json::mesh::Primitive {
    let positions: Vec<[f32; 3]> = skin.rest_vertices.iter().map(|&v| to_f32(v)).collect();
    let attributes = BTreeMap::from([
        (
            Valid(Semantic::Positions),
            buf.push(&positions, Some(Target::ArrayBuffer), Bounds::With),
        ),
        (
            Valid(Semantic::Joints(0)),
            buf.push(&skin.joints, Some(Target::ArrayBuffer), Bounds::Without),
        ),
        (
            Valid(Semantic::Weights(0)),
            buf.push(&skin.weights, Some(Target::ArrayBuffer), Bounds::Without),
        ),
    ]);
    let indices = push_indices(buf, &model.faces);
    let morphs = targets
        .targets
        .iter()
        .map(|t| json::mesh::MorphTarget {
            positions: Some(buf.push_sparse(&targets.displacements(model, t), Bounds::With)),
            normals: None,
            tangents: None,
        })
        .collect::<Vec<_>>();
    primitive(attributes, indices, (!morphs.is_empty()).then_some(morphs))
}

/// Stores triangle indices as a u32 scalar accessor.
fn push_indices(buf: &mut BufferBuilder, faces: &[[u32; 3]]) -> json::Index<json::Accessor> {
    let flat: Vec<[u32; 1]> = faces.iter().flatten().map(|&i| [i]).collect();
    buf.push(&flat, Some(Target::ElementArrayBuffer), Bounds::Without)
}

/// Inverse global rest transforms: joint k sits at J_k unrotated, so its inverse is a
/// translation by −J_k (column-major 4×4).
fn inverse_bind_matrices(rest_joints: &[DVec3]) -> Vec<[f32; 16]> {
    rest_joints
        .iter()
        .map(|&j| {
            let mut m = [0f32; 16];
            m[0] = 1.0;
            m[5] = 1.0;
            m[10] = 1.0;
            m[15] = 1.0;
            m[12..15].copy_from_slice(&to_f32(-j));
            m
        })
        .collect()
}

/// Animation data stored in the buffer: one sampler per animated property.
struct Samplers {
    times: json::Index<json::Accessor>,
    rotations: Vec<json::Index<json::Accessor>>,
    root_translation: json::Index<json::Accessor>,
    morph_weights: Option<json::Index<json::Accessor>>,
}

/// Stores keyframe times t/fps, per-joint rotations, root translation and morph weights.
fn animation_samplers(
    buf: &mut BufferBuilder,
    model: &Model,
    motion: &Motion,
    skin: &Skin,
    targets: &PoseTargets,
) -> Result<Samplers, ExportError> {
    let k = model.num_joints();
    let frames = motion.num_frames();
    let times: Vec<[f32; 1]> = (0..frames)
        .map(|t| [(t as f64 / motion.fps) as f32])
        .collect();
    if times.windows(2).any(|w| w[1][0] <= w[0][0]) {
        return Err(ExportError::input(
            "fps",
            format!(
                "{} fps over {frames} frames gives keyframe times that f32 cannot tell apart",
                motion.fps
            ),
        ));
    }
    let mut rotations = vec![Vec::with_capacity(frames); k];
    let mut previous = vec![DQuat::IDENTITY; k];
    let mut weights = Vec::with_capacity(frames * targets.len());
    for t in 0..frames {
        let pose = motion.pose(t, k);
        for (j, track) in rotations.iter_mut().enumerate() {
            let mut q = DQuat::from_scaled_axis(DVec3::from_slice(&pose[3 * j..3 * j + 3]));
            // Same hemisphere as the previous key, so interpolation takes the short way.
            if q.dot(previous[j]) < 0.0 {
                q = -q;
            }
            previous[j] = q;
            track.push([q.x as f32, q.y as f32, q.z as f32, q.w as f32]);
        }
        if !targets.is_empty() {
            let features = model.rig(motion.betas, pose).pose_feature();
            weights.extend(targets.weights(&features).map(|w| [w]));
        }
    }
    let root_translation: Vec<[f32; 3]> = motion
        .trans
        .iter()
        .map(|&tr| to_f32(skin.rest_joints[0] + tr))
        .collect();
    Ok(Samplers {
        times: buf.push(&times, None, Bounds::With),
        rotations: rotations
            .iter()
            .map(|track| buf.push(track, None, Bounds::Without))
            .collect(),
        root_translation: buf.push(&root_translation, None, Bounds::Without),
        morph_weights: (!weights.is_empty()).then(|| buf.push(&weights, None, Bounds::Without)),
    })
}

/// Adds the animation: joint j's rotation drives node j, the root translation node 0, the
/// morph weights the mesh node.
fn push_animation(root: &mut json::Root, s: Samplers, mesh_node: json::Index<json::Node>) {
    let mut animation = json::Animation {
        extensions: None,
        extras: Default::default(),
        channels: Vec::new(),
        name: Some("motion".into()),
        samplers: Vec::new(),
    };
    let mut channel = |output, node, property| {
        let sampler = json::Index::new(animation.samplers.len() as u32);
        animation.samplers.push(json::animation::Sampler {
            extensions: None,
            extras: Default::default(),
            input: s.times,
            interpolation: Valid(Interpolation::Linear),
            output,
        });
        animation.channels.push(json::animation::Channel {
            sampler,
            target: json::animation::Target {
                extensions: None,
                extras: Default::default(),
                node,
                path: Valid(property),
            },
            extensions: None,
            extras: Default::default(),
        });
    };
    for (j, &rotation) in s.rotations.iter().enumerate() {
        channel(rotation, json::Index::new(j as u32), Property::Rotation);
    }
    channel(
        s.root_translation,
        json::Index::new(0),
        Property::Translation,
    );
    if let Some(weights) = s.morph_weights {
        channel(weights, mesh_node, Property::MorphTargetWeights);
    }
    root.push(animation);
}

/// `{"targetNames": [...]}`: the morph target names Blender and three.js read.
fn target_names_extras(names: &[String]) -> Result<json::Extras, ExportError> {
    if names.is_empty() {
        return Ok(None);
    }
    let text = serde_json::to_string(&serde_json::json!({ "targetNames": names }))?;
    Ok(Some(serde_json::value::RawValue::from_string(text)?))
}

/// A point as the f32 triple a glTF accessor stores.
fn to_f32(p: DVec3) -> [f32; 3] {
    [p.x as f32, p.y as f32, p.z as f32]
}
