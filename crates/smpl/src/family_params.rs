//! smplx's keyword parameters (`betas`, `global_orient`, `body_pose`, hand, face and
//! `expression` keywords, `transl`) as the [`BodyParams`] every evaluator takes, exactly as
//! smplx 0.1.28 interprets them.
//!
//! The full pose is smplx's: SMPL `[global | body 69]`; SMPL+H `[global | body 63 | left hand
//! 45 | right hand 45]`; SMPL-X `[global | body 63 | jaw | left eye | right eye | left hand 45
//! | right hand 45]`. With `use_pca` a hand's pose is `coeffs @ hands_components[:num_pca_comps]`;
//! the hands' mean pose `hands_mean` is added unless `flat_hand_mean` (smplx's default is to add
//! it). Expression coefficients follow the shape coefficients, since SMPL-X's expression blend
//! shapes are the last columns of `shapedirs` ([`Family`](crate::Family)).

use std::collections::HashMap;

use bodykit_io::array::Field;
use bodykit_io::npz::expect_array;
use glam::DVec3;

use crate::body_params::BodyParams;
use crate::error::SmplError;
use crate::family::{HandSpace, ModelType, HAND_DIM};
use crate::model::Model;

/// How hand poses are given: smplx's constructor keywords, with smplx's defaults.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct HandOptions {
    /// Hand poses are PCA coefficients (`num_pca_comps` per hand), not 45 axis-angle values.
    pub use_pca: bool,
    /// Number of PCA components used per hand.
    pub num_pca_comps: usize,
    /// The hands' rest pose is flat; otherwise `hands_mean` is added to the hand poses.
    pub flat_hand_mean: bool,
}

impl Default for HandOptions {
    /// smplx's defaults: `use_pca=True`, `num_pca_comps=6`, `flat_hand_mean=False`.
    fn default() -> HandOptions {
        HandOptions {
            use_pca: true,
            num_pca_comps: 6,
            flat_hand_mean: false,
        }
    }
}

impl HandOptions {
    /// 45 axis-angle values per hand around `hands_mean` unless `flat_hand_mean`: the
    /// interpretation of AMASS's and moshpp's files (with `flat_hand_mean`).
    pub fn axis_angle(flat_hand_mean: bool) -> HandOptions {
        HandOptions {
            use_pca: false,
            num_pca_comps: HAND_DIM,
            flat_hand_mean,
        }
    }

    /// Values per hand pose: `num_pca_comps` with PCA, else 45.
    pub fn hand_dim(&self) -> usize {
        if self.use_pca {
            self.num_pca_comps
        } else {
            HAND_DIM
        }
    }
}

/// One body's parameters under smplx's keyword names; an empty field means zeros (smplx's
/// default for a keyword not passed).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FamilyParams {
    /// Shape coefficients, at most the model's shape columns.
    pub betas: Vec<f64>,
    /// Root rotation (3).
    pub global_orient: Vec<f64>,
    /// Body joints after the root: 69 for SMPL, 63 for SMPL+H and SMPL-X.
    pub body_pose: Vec<f64>,
    /// Left hand: PCA coefficients or 45 axis-angle values ([`HandOptions`]).
    pub left_hand_pose: Vec<f64>,
    /// Right hand, as the left.
    pub right_hand_pose: Vec<f64>,
    /// SMPL-X jaw rotation (3).
    pub jaw_pose: Vec<f64>,
    /// SMPL-X left eye rotation (3).
    pub leye_pose: Vec<f64>,
    /// SMPL-X right eye rotation (3).
    pub reye_pose: Vec<f64>,
    /// SMPL-X expression coefficients, at most the model's expression columns.
    pub expression: Vec<f64>,
    /// Translation (metres).
    pub transl: DVec3,
}

/// Where a keyword's values go in the full pose θ: (keyword, first joint, joints).
fn pose_slots(model: &Model) -> Vec<(&'static str, usize, usize)> {
    let k = model.num_joints();
    match model.model_type() {
        ModelType::Smpl => vec![("global_orient", 0, 1), ("body_pose", 1, k - 1)],
        ModelType::SmplH => vec![("global_orient", 0, 1), ("body_pose", 1, 21)],
        ModelType::SmplX => vec![
            ("global_orient", 0, 1),
            ("body_pose", 1, 21),
            ("jaw_pose", 22, 1),
            ("leye_pose", 23, 1),
            ("reye_pose", 24, 1),
        ],
    }
}

/// smplx's forward keywords, in the order of [`FamilyParams`]'s fields.
pub const KEYWORDS: [&str; 10] = [
    "betas",
    "global_orient",
    "body_pose",
    "left_hand_pose",
    "right_hand_pose",
    "jaw_pose",
    "leye_pose",
    "reye_pose",
    "expression",
    "transl",
];

impl FamilyParams {
    /// The bodies of an npz holding smplx's keywords, each (N, …) (`betas` and `expression`
    /// may be one row for all); `None` when it holds none of them. Errors name the array.
    pub fn from_fields(
        fields: &HashMap<String, Field>,
        file: &str,
    ) -> Result<Option<Vec<FamilyParams>>, SmplError> {
        let present: Vec<&str> = KEYWORDS
            .into_iter()
            .filter(|k| fields.contains_key(*k) && *k != "betas")
            .collect();
        let Some(&first) = present.first() else {
            return Ok(None);
        };
        let rows = |key: &str| -> Result<(usize, usize), SmplError> {
            let a = expect_array(fields, file, key)?;
            match a.shape[..] {
                [n, w] => Ok((n, w)),
                [w] => Ok((1, w)),
                _ => Err(SmplError::shape(file, key, "(N, values)", a.shape_str())),
            }
        };
        let n = rows(first)?.0;
        let mut bodies = vec![FamilyParams::default(); n];
        for key in KEYWORDS.into_iter().filter(|k| fields.contains_key(*k)) {
            let (count, w) = rows(key)?;
            let one_for_all = count == 1 && matches!(key, "betas" | "expression");
            if count != n && !one_for_all {
                return Err(SmplError::shape(
                    file,
                    key,
                    format!("({n}, {w}) like `{first}`"),
                    format!("({count}, {w})"),
                ));
            }
            let data = &expect_array(fields, file, key)?.data;
            crate::model::check_finite(file, key, data.iter())?;
            for (b, body) in bodies.iter_mut().enumerate() {
                let row = if one_for_all { 0 } else { b };
                let values = data[row * w..(row + 1) * w].to_vec();
                match key {
                    "transl" if w == 3 => body.transl = DVec3::from_slice(&values),
                    "transl" => {
                        return Err(SmplError::shape(
                            file,
                            key,
                            format!("({n}, 3)"),
                            format!("({count}, {w})"),
                        ))
                    }
                    _ => *body.keyword_mut(key) = values,
                }
            }
        }
        Ok(Some(bodies))
    }

    /// The field of keyword `name` (not `transl`).
    fn keyword_mut(&mut self, name: &str) -> &mut Vec<f64> {
        match name {
            "betas" => &mut self.betas,
            "global_orient" => &mut self.global_orient,
            "body_pose" => &mut self.body_pose,
            "jaw_pose" => &mut self.jaw_pose,
            "leye_pose" => &mut self.leye_pose,
            "reye_pose" => &mut self.reye_pose,
            "expression" => &mut self.expression,
            "left_hand_pose" => &mut self.left_hand_pose,
            _ => &mut self.right_hand_pose,
        }
    }

    /// The value of keyword `name`.
    fn keyword(&self, name: &str) -> &[f64] {
        match name {
            "global_orient" => &self.global_orient,
            "body_pose" => &self.body_pose,
            "jaw_pose" => &self.jaw_pose,
            "leye_pose" => &self.leye_pose,
            "reye_pose" => &self.reye_pose,
            "left_hand_pose" => &self.left_hand_pose,
            _ => &self.right_hand_pose,
        }
    }

    /// The body as [`BodyParams`] for `model`: β holds all `num_betas` columns (shape, then
    /// expression), θ the full pose with the hands mapped and their mean added.
    pub fn body_params(&self, model: &Model, hands: &HandOptions) -> Result<BodyParams, SmplError> {
        let shape = model.num_shape_betas();
        let mut betas = vec![0.0; model.num_betas];
        fill("betas", &mut betas[..shape], &self.betas, "at most")?;
        fill(
            "expression",
            &mut betas[shape..],
            &self.expression,
            "at most",
        )?;
        let mut pose = vec![0.0; 3 * model.num_joints()];
        for (name, first, count) in pose_slots(model) {
            fill(
                name,
                &mut pose[3 * first..3 * (first + count)],
                self.keyword(name),
                "exactly",
            )?;
        }
        if let Some(first) = model.model_type().first_hand_joint() {
            let map = HandMap::new(model, hands)?;
            for (side, name) in ["left_hand_pose", "right_hand_pose"]
                .into_iter()
                .enumerate()
            {
                let values = self.keyword(name);
                let dim = hands.hand_dim();
                if !values.is_empty() && values.len() != dim {
                    return Err(SmplError::shape(
                        "parameters",
                        name,
                        format!("({dim},)"),
                        format!("({},)", values.len()),
                    ));
                }
                let at = 3 * (first + side * crate::family::HAND_JOINTS);
                map.apply(side, values, &mut pose[at..at + HAND_DIM]);
            }
        } else {
            for name in ["left_hand_pose", "right_hand_pose"] {
                if !self.keyword(name).is_empty() {
                    return Err(SmplError::value(
                        "parameters",
                        name,
                        format!("{} has no hand joints", model.source),
                    ));
                }
            }
        }
        if model.model_type() != ModelType::SmplX {
            for name in ["jaw_pose", "leye_pose", "reye_pose"] {
                if !self.keyword(name).is_empty() {
                    return Err(SmplError::value(
                        "parameters",
                        name,
                        format!("{} is not an SMPL-X model", model.source),
                    ));
                }
            }
        }
        Ok(BodyParams::new(betas, pose, self.transl))
    }
}

/// Copies `values` into the start of `dst`: `rule` "exactly" wants all of `dst` (or none),
/// "at most" up to its length.
fn fill(key: &str, dst: &mut [f64], values: &[f64], rule: &str) -> Result<(), SmplError> {
    let fits = match rule {
        "exactly" => values.is_empty() || values.len() == dst.len(),
        _ => values.len() <= dst.len(),
    };
    if !fits {
        return Err(SmplError::shape(
            "parameters",
            key,
            format!("{rule} ({},)", dst.len()),
            format!("({},)", values.len()),
        ));
    }
    dst[..values.len()].copy_from_slice(values);
    Ok(())
}

/// The affine map from a hand keyword to the hand's 45 full-pose values:
/// θ_hand = mean + Cᵀ c (PCA) or mean + c (axis-angle).
#[derive(Debug, Clone)]
pub struct HandMap<'a> {
    /// The hands' PCA components, when `use_pca`.
    spaces: Option<&'a [HandSpace; 2]>,
    /// Components used per hand.
    num_pca_comps: usize,
    /// The two hands' mean poses (zeros when `flat_hand_mean`).
    mean: [Vec<f64>; 2],
}

impl<'a> HandMap<'a> {
    /// The map for `model`'s hands under `opts`; errors name the array or option that is
    /// missing or too small.
    pub fn new(model: &'a Model, opts: &HandOptions) -> Result<HandMap<'a>, SmplError> {
        let src = model.source.as_str();
        let needs = |key: &str| {
            model.family.hands.as_ref().ok_or_else(|| {
                SmplError::value(
                    src,
                    key,
                    format!(
                        "the model has no hand pose space (`{key}`); pass 45 axis-angle values per hand with use_pca = false{}",
                        if key.starts_with("hands_mean") { " and flat_hand_mean = true" } else { "" }
                    ),
                )
            })
        };
        let spaces = if opts.use_pca {
            let spaces = needs("hands_componentsl")?;
            for (space, side) in spaces.iter().zip(["l", "r"]) {
                if opts.num_pca_comps > space.num_components() {
                    return Err(SmplError::value(
                        src,
                        "num_pca_comps",
                        format!(
                            "{} PCA components asked for, `hands_components{side}` has {}",
                            opts.num_pca_comps,
                            space.num_components()
                        ),
                    ));
                }
            }
            Some(spaces)
        } else {
            None
        };
        let mean = if opts.flat_hand_mean {
            [vec![0.0; HAND_DIM], vec![0.0; HAND_DIM]]
        } else {
            let spaces = needs("hands_meanl")?;
            [spaces[0].mean.clone(), spaces[1].mean.clone()]
        };
        Ok(HandMap {
            spaces,
            num_pca_comps: opts.num_pca_comps,
            mean,
        })
    }

    /// Writes hand `side`'s (0 left, 1 right) 45 full-pose values for keyword `values`
    /// (empty: zeros) into `out`.
    pub fn apply(&self, side: usize, values: &[f64], out: &mut [f64]) {
        out.copy_from_slice(&self.mean[side]);
        match self.spaces {
            Some(spaces) => {
                for (c, row) in values
                    .iter()
                    .zip(spaces[side].components.chunks_exact(HAND_DIM))
                {
                    for (o, r) in out.iter_mut().zip(row) {
                        *o += c * r;
                    }
                }
            }
            None => {
                for (o, v) in out.iter_mut().zip(values) {
                    *o += v;
                }
            }
        }
    }

    /// ∂θ_hand/∂(keyword value `i`) for hand `side`: row `i` of the used components, or the
    /// unit vector e_i for axis-angle.
    fn column(&self, side: usize, i: usize) -> Vec<f64> {
        match self.spaces {
            Some(spaces) => spaces[side].components[i * HAND_DIM..(i + 1) * HAND_DIM].to_vec(),
            None => (0..HAND_DIM).map(|j| f64::from(u8::from(j == i))).collect(),
        }
    }

    /// Values per hand keyword.
    fn dim(&self) -> usize {
        match self.spaces {
            Some(_) => self.num_pca_comps,
            None => HAND_DIM,
        }
    }
}

/// A Jacobian in [β | θ | t] (`rows` rows, `model.num_betas + 3K + 3` columns, from
/// [`Model::forward_jacobian`] at [`FamilyParams::body_params`]) in the keyword columns
/// [betas and expression | θ of the non-hand joints | left hand | right hand | transl]: the
/// hand columns go through the hand map's linear part (the PCA components under `use_pca`).
pub fn keyword_jacobian(
    model: &Model,
    hands: &HandOptions,
    jac: &[f64],
    rows: usize,
) -> Result<Vec<f64>, SmplError> {
    let k = model.num_joints();
    let cols = model.num_betas + 3 * k + 3;
    if jac.len() != rows * cols {
        return Err(SmplError::shape(
            "parameters",
            "jacobian",
            format!("({rows}, {cols})"),
            format!("{} values", jac.len()),
        ));
    }
    let Some(first) = model.model_type().first_hand_joint() else {
        return Ok(jac.to_vec());
    };
    let map = HandMap::new(
        model,
        &HandOptions {
            flat_hand_mean: true,
            ..*hands
        },
    )?;
    let dim = map.dim();
    let hand_col = model.num_betas + 3 * first;
    let rest = hand_col + 2 * HAND_DIM;
    let out_cols = hand_col + 2 * dim + (cols - rest);
    let columns: Vec<Vec<f64>> = (0..2)
        .flat_map(|side| (0..dim).map(move |i| (side, i)))
        .map(|(side, i)| map.column(side, i))
        .collect();
    let mut out = Vec::with_capacity(rows * out_cols);
    for row in jac.chunks_exact(cols) {
        out.extend_from_slice(&row[..hand_col]);
        for (c, col) in columns.iter().enumerate() {
            let side = c / dim.max(1);
            let base = hand_col + side * HAND_DIM;
            out.push(
                col.iter()
                    .zip(&row[base..base + HAND_DIM])
                    .map(|(a, b)| a * b)
                    .sum(),
            );
        }
        out.extend_from_slice(&row[rest..]);
    }
    Ok(out)
}
