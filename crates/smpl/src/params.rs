//! Per-body parameter files (`P.npz`): `betas` (|β|,) or (B, |β|), `poses` (B, ≥3K), `trans` (B, 3);
//! AMASS motion files (`poses` (T, 156), `betas` (16,), `trans`, `mocap_framerate`) as they are.
//!
//! Values must be finite and lie within [`POSE_LIMIT`], [`BETA_LIMIT`] and [`TRANS_LIMIT`]: far
//! beyond those (e.g. a pose of 1e300) the f64 and f32 forward passes give non-finite vertices.

use std::collections::HashMap;
use std::path::Path;

use bodykit_io::array::{Array, Field};
use bodykit_io::npz::{expect_array, read_npz};
use glam::DVec3;

use crate::body_params::BodyParams;
use crate::error::SmplError;
use crate::model::Model;
use crate::points::from_flat;

/// Largest |pose| value, radians: over a thousand turns, where f32 still resolves 1 mrad.
pub const POSE_LIMIT: f64 = 1e4;
/// Largest |β|, in standard deviations (real bodies lie within ±5).
pub const BETA_LIMIT: f64 = 1e4;
/// Largest |trans| coordinate, metres: 1000 km, where f32 vertices still lie 6 cm apart.
pub const TRANS_LIMIT: f64 = 1e6;

/// Shape, pose and translation of B bodies (or T frames of one subject).
#[derive(Debug, Clone, PartialEq)]
pub struct Params {
    /// (B, num_betas) row-major; one row repeated when the file held a single (|β|,) vector.
    pub betas: Vec<f64>,
    /// |β| per body, the row length of `betas`.
    pub num_betas: usize,
    /// (B, pose_dim) row-major axis-angle, root first.
    pub poses: Vec<f64>,
    /// 3K per body, the row length of `poses` (K joints, 3 axis-angle numbers each).
    pub pose_dim: usize,
    /// (B,) translations; zeros when the file has no `trans`.
    pub trans: Vec<DVec3>,
    /// Frames per second (`mocap_framerate` or `fps`), when given.
    pub framerate: Option<f64>,
    /// Where the parameters came from (file path, or a name the caller gave), for errors.
    pub source: String,
}

impl Params {
    /// Reads a parameter `.npz`; `poses` is required, `betas` and `trans` default to zero.
    pub fn load(path: &Path) -> Result<Params, SmplError> {
        Self::from_fields(&read_npz(path)?, &path.display().to_string())
    }

    /// [`load`](Self::load) from the arrays of an `.npz` already read (`file` names it in
    /// errors), for callers that also need its other keys.
    pub fn from_fields(fields: &HashMap<String, Field>, file: &str) -> Result<Params, SmplError> {
        let file = file.to_string();
        let poses = expect_array(fields, &file, "poses")?;
        let (b, pose_dim) = match poses.shape[..] {
            [b, d] => (b, d),
            [d] => (1, d),
            _ => {
                return Err(SmplError::shape(
                    &file,
                    "poses",
                    "(B, 72) or (72,)",
                    poses.shape_str(),
                ))
            }
        };
        check_bounds(&file, "poses", poses, POSE_LIMIT, "rad")?;
        let (betas, num_betas) = match fields.get("betas") {
            None => (Vec::new(), 0),
            Some(_) => {
                let a = expect_array(fields, &file, "betas")?;
                check_bounds(&file, "betas", a, BETA_LIMIT, "standard deviations")?;
                match a.shape[..] {
                    [nb] => (a.data.repeat(b), nb),
                    [rows, nb] if rows == b => (a.data.clone(), nb),
                    [1, nb] => (a.data.repeat(b), nb),
                    _ => {
                        return Err(SmplError::shape(
                            &file,
                            "betas",
                            format!("(|β|,) or ({b}, |β|)"),
                            a.shape_str(),
                        ))
                    }
                }
            }
        };
        let trans = match fields.get("trans") {
            None => vec![DVec3::ZERO; b],
            Some(_) => {
                let a = expect_array(fields, &file, "trans")?;
                check_bounds(&file, "trans", a, TRANS_LIMIT, "m")?;
                let ok =
                    matches!(a.shape[..], [rows, 3] if rows == b) || (b == 1 && a.shape == [3]);
                if !ok {
                    return Err(SmplError::shape(
                        &file,
                        "trans",
                        format!("({b}, 3)"),
                        a.shape_str(),
                    ));
                }
                from_flat(&a.data)
            }
        };
        let framerate = ["mocap_framerate", "fps"]
            .iter()
            .find_map(|k| match fields.get(*k) {
                Some(Field::Array(a)) if a.data.len() == 1 => Some((*k, a.data[0])),
                _ => None,
            });
        if let Some((key, fps)) = framerate.filter(|(_, fps)| !(fps.is_finite() && *fps > 0.0)) {
            return Err(SmplError::value(
                &file,
                key,
                format!("{fps} frames per second, expected a positive number"),
            ));
        }
        let framerate = framerate.map(|(_, fps)| fps);
        Ok(Params {
            betas,
            num_betas,
            poses: poses.data.clone(),
            pose_dim,
            trans,
            framerate,
            source: file,
        })
    }

    /// Number of bodies/frames B.
    pub fn num_bodies(&self) -> usize {
        self.trans.len()
    }

    /// Body `b` for `model`: its shape cut to the model's shape components (extra components do
    /// not exist in the model; SMPL-X's expression columns are not shape) and the first 3K pose
    /// values (e.g. 72 of AMASS's 156 for SMPL).
    pub fn body(&self, b: usize, model: &Model) -> Result<BodyParams, SmplError> {
        let need = 3 * model.num_joints();
        if self.pose_dim < need {
            return Err(SmplError::shape(
                &self.source,
                "poses",
                format!(
                    "({}, >= {need}) for a {}-joint model",
                    self.num_bodies(),
                    model.num_joints()
                ),
                format!("({}, {})", self.num_bodies(), self.pose_dim),
            ));
        }
        let betas = &self.betas[b * self.num_betas..(b + 1) * self.num_betas];
        Ok(BodyParams::new(
            &betas[..betas.len().min(model.num_shape_betas())],
            self.poses[b * self.pose_dim..][..need].to_vec(),
            self.trans[b],
        ))
    }
}

/// Errors on the first value of `a` that is not finite or exceeds ±`limit`, naming its index.
fn check_bounds(file: &str, key: &str, a: &Array, limit: f64, unit: &str) -> Result<(), SmplError> {
    let Some(i) = a
        .data
        .iter()
        .position(|x| !x.is_finite() || x.abs() > limit)
    else {
        return Ok(());
    };
    let x = a.data[i];
    let mut index = Vec::with_capacity(a.shape.len());
    let mut rest = i;
    for &d in a.shape.iter().rev() {
        index.push((rest % d).to_string());
        rest /= d;
    }
    index.reverse();
    let at = format!("{key}[{}] = {x:e}", index.join(", "));
    let message = if x.is_finite() {
        format!("{at} is outside the accepted ±{limit:e} {unit}")
    } else {
        format!("{at} is not finite")
    };
    Err(SmplError::value(file, key, message))
}
