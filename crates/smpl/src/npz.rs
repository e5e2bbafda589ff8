//! A model as an `.npz` in the smplx / AMASS layout: which arrays, in which dtypes and shapes
//! ([`bodykit_io::npz`] reads and writes the archive).

use std::path::Path;

use bodykit_io::atomic::Sink;
use bodykit_io::npz::{write_npz, Compression, NpzWriter};

use crate::error::SmplError;
use crate::model::Model;

/// Writes `model` as an `.npz` in the smplx / AMASS layout, atomically.
pub fn write_model_npz(model: &Model, path: &Path) -> Result<(), SmplError> {
    let n = model.num_vertices() as u64;
    let k = model.num_joints() as u64;
    let nb = model.num_betas as u64;
    let mut dense_j = vec![0.0; (k * n) as usize];
    for (j, row) in model.j_regressor.iter().enumerate() {
        for &(v, w) in row {
            dense_j[j * n as usize + v as usize] += w;
        }
    }
    let parents: Vec<i64> = model
        .parents
        .iter()
        .map(|p| p.map_or(4294967295, |p| p as i64))
        .chain(0..k as i64)
        .collect();
    let faces: Vec<i64> = model.faces.iter().flatten().map(|&i| i as i64).collect();
    let pose_features = model.num_pose_features() as u64;
    Ok(write_npz(path, Compression::Stored, |npz| {
        npz.array(
            "v_template",
            &[n, 3],
            crate::points::flat(&model.v_template),
        )?;
        npz.array("f", &[model.faces.len() as u64, 3], &faces)?;
        npz.array("shapedirs", &[n, 3, nb], &model.shapedirs)?;
        npz.array("posedirs", &[n, 3, pose_features], &model.posedirs)?;
        npz.array("J_regressor", &[k, n], &dense_j)?;
        npz.array("weights", &[n, k], &model.weights)?;
        npz.array("kintree_table", &[2, k], &parents)?;
        npz.strings(
            "joint_names",
            &[model.joint_names.len() as u64],
            &model.joint_names,
        )?;
        write_family(npz, model)?;
        npz.strings("gender", &[1], &[model.gender.as_str()])
    })?)
}

/// The SMPL+H / SMPL-X arrays of `model.family`, under the official names.
fn write_family(npz: &mut NpzWriter<&mut dyn Sink>, model: &Model) -> std::io::Result<()> {
    let family = &model.family;
    if let Some(hands) = &family.hands {
        for (hand, side) in hands.iter().zip(["l", "r"]) {
            let c = hand.num_components() as u64;
            npz.array(
                &format!("hands_components{side}"),
                &[c, 45],
                &hand.components,
            )?;
            npz.array(&format!("hands_mean{side}"), &[45], &hand.mean)?;
        }
    }
    let index = |idx: &[u32]| idx.iter().map(|&i| i as i64).collect::<Vec<i64>>();
    if let Some(lmk) = &family.landmarks {
        let l = lmk.faces_idx.len() as u64;
        npz.array("lmk_faces_idx", &[l], &index(&lmk.faces_idx))?;
        npz.array("lmk_bary_coords", &[l, 3], lmk.bary_coords.as_flattened())?;
        if !lmk.dynamic_faces_idx.is_empty() {
            let (bins, c) = (lmk.dynamic_shape.0 as u64, lmk.dynamic_shape.1 as u64);
            npz.array(
                "dynamic_lmk_faces_idx",
                &[bins, c],
                &index(&lmk.dynamic_faces_idx),
            )?;
            npz.array(
                "dynamic_lmk_bary_coords",
                &[bins, c, 3],
                lmk.dynamic_bary_coords.as_flattened(),
            )?;
        }
    }
    if let Some(tc) = &family.tex_coords {
        npz.array("vt", &[tc.vt.len() as u64, 2], tc.vt.as_flattened())?;
        let ft: Vec<u32> = tc.ft.iter().flatten().copied().collect();
        npz.array("ft", &[tc.ft.len() as u64, 3], &index(&ft))?;
    }
    Ok(())
}
