//! An independent implementation of glTF's skinning semantics for the export tests (node TRS
//! hierarchy, joint matrix = global(joint) · inverseBind, morph targets before skinning), run
//! on an asset parsed by the `gltf` crate.

#![allow(dead_code)] // each test file uses a different part

use glam::{DMat4, DQuat, DVec3};
use gltf::animation::util::ReadOutputs;

/// Everything glTF skinning needs, read from a parsed asset.
pub struct Skinned {
    pub parents: Vec<Option<usize>>,
    pub rest: Vec<(DVec3, DQuat, DVec3)>,
    pub mesh_node: usize,
    pub joints: Vec<usize>,
    pub inverse_bind: Vec<DMat4>,
    pub positions: Vec<DVec3>,
    pub skin_joints: Vec<[u16; 4]>,
    pub skin_weights: Vec<[f32; 4]>,
    pub targets: Vec<Vec<DVec3>>,
    pub times: Vec<f32>,
    pub rotations: Vec<(usize, Vec<DQuat>)>,
    pub translations: Vec<(usize, Vec<DVec3>)>,
    pub morph_weights: Vec<f32>,
}

fn vec3(v: [f32; 3]) -> DVec3 {
    DVec3::new(v[0].into(), v[1].into(), v[2].into())
}

impl Skinned {
    pub fn read(document: &gltf::Document, buffers: &[Vec<u8>]) -> Skinned {
        let get = |b: gltf::Buffer| buffers.get(b.index()).map(|d| d.as_slice());
        let mut parents = vec![None; document.nodes().len()];
        for node in document.nodes() {
            for child in node.children() {
                parents[child.index()] = Some(node.index());
            }
        }
        let rest = document
            .nodes()
            .map(|n| {
                let (t, r, s) = n.transform().decomposed();
                (
                    vec3(t),
                    DQuat::from_xyzw(r[0].into(), r[1].into(), r[2].into(), r[3].into()),
                    vec3(s),
                )
            })
            .collect();
        let mesh_node = document
            .nodes()
            .find(|n| n.skin().is_some())
            .expect("a skinned node");
        let skin = mesh_node.skin().unwrap();
        let inverse_bind = skin
            .reader(get)
            .read_inverse_bind_matrices()
            .unwrap()
            .map(|m| DMat4::from_cols_array_2d(&m.map(|c| c.map(f64::from))))
            .collect();
        let primitive = mesh_node.mesh().unwrap().primitives().next().unwrap();
        let reader = primitive.reader(get);
        let targets = reader
            .read_morph_targets()
            .map(|(p, _, _)| p.unwrap().map(vec3).collect())
            .collect();
        let animation = document.animations().next().unwrap();
        let mut times = Vec::new();
        let (mut rotations, mut translations, mut morph_weights) =
            (Vec::new(), Vec::new(), Vec::new());
        for channel in animation.channels() {
            let node = channel.target().node().index();
            let reader = channel.reader(get);
            times = reader.read_inputs().unwrap().collect();
            match reader.read_outputs().unwrap() {
                ReadOutputs::Rotations(r) => rotations.push((
                    node,
                    r.into_f32()
                        .map(|q| {
                            DQuat::from_xyzw(q[0].into(), q[1].into(), q[2].into(), q[3].into())
                        })
                        .collect(),
                )),
                ReadOutputs::Translations(t) => translations.push((node, t.map(vec3).collect())),
                ReadOutputs::MorphTargetWeights(w) => morph_weights = w.into_f32().collect(),
                ReadOutputs::Scales(_) => panic!("no scale animation expected"),
            }
        }
        Skinned {
            parents,
            rest,
            mesh_node: mesh_node.index(),
            joints: skin.joints().map(|j| j.index()).collect(),
            inverse_bind,
            positions: reader.read_positions().unwrap().map(vec3).collect(),
            skin_joints: reader.read_joints(0).unwrap().into_u16().collect(),
            skin_weights: reader.read_weights(0).unwrap().into_f32().collect(),
            targets,
            times,
            rotations,
            translations,
            morph_weights,
        }
    }

    /// World-space vertices at keyframe `frame`, by the glTF 2.0 spec's skinning equations.
    pub fn evaluate(&self, frame: usize) -> Vec<DVec3> {
        let mut trs = self.rest.clone();
        for (node, keys) in &self.rotations {
            trs[*node].1 = keys[frame];
        }
        for (node, keys) in &self.translations {
            trs[*node].0 = keys[frame];
        }
        let local: Vec<DMat4> = trs
            .iter()
            .map(|&(t, r, s)| DMat4::from_scale_rotation_translation(s, r, t))
            .collect();
        let mut global = vec![None; local.len()];
        fn world(
            i: usize,
            parents: &[Option<usize>],
            local: &[DMat4],
            global: &mut [Option<DMat4>],
        ) -> DMat4 {
            if let Some(m) = global[i] {
                return m;
            }
            let m = match parents[i] {
                Some(p) => world(p, parents, local, global) * local[i],
                None => local[i],
            };
            global[i] = Some(m);
            m
        }
        let joint_matrices: Vec<DMat4> = self
            .joints
            .iter()
            .zip(&self.inverse_bind)
            .map(|(&j, ibm)| world(j, &self.parents, &local, &mut global) * *ibm)
            .collect();
        let m = self.targets.len();
        let weights = &self.morph_weights[frame * m..(frame + 1) * m];
        (0..self.positions.len())
            .map(|v| {
                let mut p = self.positions[v];
                for (target, &w) in self.targets.iter().zip(weights) {
                    p += f64::from(w) * target[v];
                }
                let mut skinning = DMat4::ZERO;
                for (&j, &w) in self.skin_joints[v].iter().zip(&self.skin_weights[v]) {
                    skinning += joint_matrices[j as usize] * f64::from(w);
                }
                (skinning * p.extend(1.0)).truncate()
            })
            .collect()
    }
}

/// Largest per-coordinate distance between two vertex lists.
pub fn max_deviation(a: &[DVec3], b: &[DVec3]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(p, q)| (*p - *q).abs().max_element())
        .fold(0.0, f64::max)
}
