//! `<subject>/shape.npz`: a subject's stage-I result, which each of its trials' stage II starts
//! from: shape β, latent markers and their labels, suspect markers, the pooled frames used and
//! their poses, and the model fitted (its name and gender). Floats are stored as `<f8`, so a
//! shape read back is bit-for-bit the one written.

use std::collections::HashMap;
use std::path::Path;

use bodykit_io::array::Field;
use bodykit_io::npz::{expect_array, expect_field, read_npz};
use bodykit_smpl::Model;
use glam::DVec3;

use crate::body::Body;
use crate::output::{npz_bytes, NpyArray};
use crate::stage1::{self, ShapeFit};
use crate::MoshError;

/// A subject's shape and what it was fitted with.
#[derive(Clone, Debug, PartialEq)]
pub struct SubjectShape {
    /// Stage I's result.
    pub shape: ShapeFit,
    /// Labels of the latent markers, in order.
    pub labels: Vec<String>,
    /// The model, as [`Model::load`] names it.
    pub model: String,
    /// Its gender and how it was chosen (`female (auto)`).
    pub gender: String,
    /// Stage I's seconds.
    pub stage1_s: f64,
}

impl SubjectShape {
    /// The `.npz` bytes.
    pub fn to_npz(&self) -> Result<Vec<u8>, MoshError> {
        let s = &self.shape;
        let (m, f) = (s.latent.len(), s.frames.len());
        let np = s.poses.first().map_or(0, Vec::len);
        let flat = |v: &[DVec3]| v.iter().flat_map(|p| p.to_array()).collect::<Vec<f64>>();
        npz_bytes(&[
            ("betas", NpyArray::f64(&[s.betas.len()], s.betas.to_vec())),
            ("latent", NpyArray::f64(&[m, 3], flat(&s.latent))),
            ("labels", NpyArray::strings(&self.labels)),
            (
                "suspect",
                NpyArray::f64(
                    &[m],
                    s.suspect.iter().map(|&b| f64::from(u8::from(b))).collect(),
                ),
            ),
            (
                "frames",
                NpyArray::f64(&[f], s.frames.iter().map(|&t| t as f64).collect()),
            ),
            ("poses", NpyArray::f64(&[f, np], s.poses.concat())),
            ("trans", NpyArray::f64(&[f, 3], flat(&s.trans))),
            ("model", NpyArray::scalar_str(&self.model)),
            ("gender", NpyArray::scalar_str(&self.gender)),
            ("stage1_s", NpyArray::f64(&[], vec![self.stage1_s])),
        ])
    }

    /// Reads `shape.npz` and loads its model; the latent markers are attached to their nearest
    /// triangles as stage I attached them.
    pub fn load(path: &Path) -> Result<(SubjectShape, Model), MoshError> {
        let file = path.display().to_string();
        let fields = read_npz(path)?;
        let bad = |key: &str, what: &str| MoshError::Input(format!("{file}: `{key}` {what}"));
        let floats = |key: &str| -> Result<Vec<f64>, MoshError> {
            Ok(expect_array(&fields, &file, key)?.data.clone())
        };
        let text = |key: &str| text_field(&fields, &file, key);
        let points = |key: &str| -> Result<Vec<DVec3>, MoshError> {
            let v = floats(key)?;
            if !v.len().is_multiple_of(3) {
                return Err(bad(key, "is not a list of 3-vectors"));
            }
            Ok(v.chunks_exact(3).map(DVec3::from_slice).collect())
        };
        let betas = floats("betas")?;
        let latent = points("latent")?;
        let labels = text("labels")?;
        let suspect: Vec<bool> = floats("suspect")?.iter().map(|&x| x != 0.0).collect();
        if labels.len() != latent.len() || suspect.len() != latent.len() {
            return Err(bad("labels", "and `latent`, `suspect` differ in length"));
        }
        let frames: Vec<usize> = floats("frames")?.iter().map(|&t| t as usize).collect();
        let trans = points("trans")?;
        let poses_flat = floats("poses")?;
        if trans.len() != frames.len()
            || (!frames.is_empty() && !poses_flat.len().is_multiple_of(frames.len()))
        {
            return Err(bad("poses", "and `trans` do not match `frames`"));
        }
        let np = poses_flat.len().checked_div(frames.len()).unwrap_or(0);
        let model_name = text("model")?.concat();
        let model = Model::load(&model_name)?;
        if betas.len() != model.num_betas {
            return Err(bad(
                "betas",
                &format!(
                    "has {} values, model {model_name} {}",
                    betas.len(),
                    model.num_betas
                ),
            ));
        }
        let betas: bodykit_smpl::Betas = betas.into_iter().collect();
        let attachments = stage1::attach(&Body::new(&model), &betas, &latent);
        let shape = ShapeFit {
            betas,
            latent,
            attachments,
            frames,
            poses: poses_flat.chunks(np.max(1)).map(<[f64]>::to_vec).collect(),
            trans,
            suspect,
        };
        let subject = SubjectShape {
            shape,
            labels,
            model: model_name,
            gender: text("gender")?.concat(),
            stage1_s: floats("stage1_s")?.first().copied().unwrap_or(0.0),
        };
        Ok((subject, model))
    }
}

/// A string field.
fn text_field(
    fields: &HashMap<String, Field>,
    file: &str,
    key: &str,
) -> Result<Vec<String>, MoshError> {
    match expect_field(fields, file, key)? {
        Field::Text(t) => Ok(t.clone()),
        other => Err(MoshError::Input(format!(
            "{file}: `{key}` should be strings, found {}",
            other.describe()
        ))),
    }
}
