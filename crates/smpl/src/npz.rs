//! A model as an `.npz` in the smplx / AMASS layout: which arrays, in which dtypes and shapes
//! ([`bodykit_io::npz`] reads and writes the archive).

use std::path::Path;

use bodykit_io::npz::{write_npz, Compression};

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
        npz.strings("gender", &[1], &[model.gender.as_str()])
    })?)
}
