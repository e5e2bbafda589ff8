//! What SMPL+H and SMPL-X add to SMPL: the model type, expression columns, hand PCA, face
//! landmarks and texture coordinates, as the official files carry them.
//!
//! SMPL-X's expression blend shapes stay in [`Model::shapedirs`](crate::Model) as its last
//! [`Family::num_expression`] columns, the way smplx concatenates `[betas, expression]` and
//! `[shapedirs, expr_dirs]`: every evaluator then poses expressions with no special case, and
//! the Jacobians' shape columns include them.

use glam::DVec3;

use crate::error::SmplError;

/// Which member of the SMPL family a model is, by its kinematic tree.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum ModelType {
    /// SMPL: 24 joints (or any other tree: a body part, a custom rig).
    #[default]
    Smpl,
    /// SMPL+H: 22 body joints and 15 per hand, 52 in all.
    SmplH,
    /// SMPL-X: 22 body joints, jaw, two eyes and 15 per hand, 55 in all.
    SmplX,
}

impl ModelType {
    /// The type a kinematic tree of `num_joints` joints belongs to.
    pub fn of_joints(num_joints: usize) -> ModelType {
        match num_joints {
            52 => ModelType::SmplH,
            55 => ModelType::SmplX,
            _ => ModelType::Smpl,
        }
    }

    /// The name smplx and AMASS use: `smpl`, `smplh`, `smplx`.
    pub fn as_str(self) -> &'static str {
        match self {
            ModelType::Smpl => "smpl",
            ModelType::SmplH => "smplh",
            ModelType::SmplX => "smplx",
        }
    }

    /// Index of the first left-hand joint (the right hand's 15 follow), if the type has hands.
    pub fn first_hand_joint(self) -> Option<usize> {
        match self {
            ModelType::Smpl => None,
            ModelType::SmplH => Some(22),
            ModelType::SmplX => Some(25),
        }
    }
}

/// Joints per hand in SMPL+H and SMPL-X.
pub const HAND_JOINTS: usize = 15;
/// Axis-angle values per hand (15 joints × 3).
pub const HAND_DIM: usize = 3 * HAND_JOINTS;

/// One hand's pose space: PCA components (rows of 45 axis-angle values) and the mean pose.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct HandSpace {
    /// `hands_components{l,r}`: (C, 45) row-major, C ≤ 45.
    pub components: Vec<f64>,
    /// `hands_mean{l,r}`: (45,).
    pub mean: Vec<f64>,
}

impl HandSpace {
    /// Number of PCA components C.
    pub fn num_components(&self) -> usize {
        self.components.len() / HAND_DIM
    }
}

/// SMPL-X's face landmarks: points at barycentric coordinates of faces.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Landmarks {
    /// `lmk_faces_idx`: (L,) face per static landmark.
    pub faces_idx: Vec<u32>,
    /// `lmk_bary_coords`: (L, 3).
    pub bary_coords: Vec<[f64; 3]>,
    /// `dynamic_lmk_faces_idx`: (bins, C) contour faces per head-yaw bin, row-major.
    pub dynamic_faces_idx: Vec<u32>,
    /// `dynamic_lmk_bary_coords`: (bins, C, 3) row-major.
    pub dynamic_bary_coords: Vec<[f64; 3]>,
    /// (bins, C) of the dynamic arrays; (0, 0) when the file has none.
    pub dynamic_shape: (usize, usize),
}

impl Landmarks {
    /// The static landmarks on a posed mesh (`faces` and `vertices` of the model), as smplx's
    /// `vertices2landmarks`.
    pub fn points(&self, faces: &[[u32; 3]], vertices: &[DVec3]) -> Vec<DVec3> {
        self.faces_idx
            .iter()
            .zip(&self.bary_coords)
            .map(|(&f, b)| {
                let [i, j, k] = faces[f as usize];
                b[0] * vertices[i as usize]
                    + b[1] * vertices[j as usize]
                    + b[2] * vertices[k as usize]
            })
            .collect()
    }
}

/// Texture coordinates: `vt` (T, 2) and per-face indices into them, `ft` (F, 3).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TexCoords {
    /// `vt`.
    pub vt: Vec<[f64; 2]>,
    /// `ft`, one row per face of the model.
    pub ft: Vec<[u32; 3]>,
}

/// The family data of a model beyond SMPL's Φ; [`Family::default`] is none (plain SMPL, or an
/// SMPL+H file without hand PCA). The type itself follows the tree: [`Model::model_type`](crate::Model::model_type).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Family {
    /// The last `num_expression` columns of `shapedirs` are expression blend shapes (SMPL-X).
    pub num_expression: usize,
    /// Left and right hand pose spaces, when the file has all of `hands_components{l,r}` and
    /// `hands_mean{l,r}`.
    pub hands: Option<[HandSpace; 2]>,
    /// Face landmarks (SMPL-X).
    pub landmarks: Option<Landmarks>,
    /// Texture coordinates, when the file has `vt` and `ft`.
    pub tex_coords: Option<TexCoords>,
}

impl Family {
    /// Checks the family data against a model of `f` faces, `k` joints and `num_columns`
    /// shape-and-expression columns; errors name the array.
    pub fn validate(
        &self,
        src: &str,
        f: usize,
        k: usize,
        num_columns: usize,
    ) -> Result<(), SmplError> {
        if self.num_expression > num_columns {
            return Err(SmplError::value(
                src,
                "shapedirs",
                format!(
                    "{} expression columns, but only {num_columns} columns",
                    self.num_expression
                ),
            ));
        }
        if let Some(hands) = &self.hands {
            if ModelType::of_joints(k) == ModelType::Smpl {
                return Err(SmplError::value(
                    src,
                    "hands_componentsl",
                    format!("hand pose spaces need an SMPL+H (52) or SMPL-X (55) tree, this one has {k} joints"),
                ));
            }
            for (hand, side) in hands.iter().zip(["l", "r"]) {
                if hand.components.len() % HAND_DIM != 0 || hand.num_components() > HAND_DIM {
                    return Err(SmplError::shape(
                        src,
                        format!("hands_components{side}"),
                        "(C, 45) with C <= 45",
                        format!("{} values", hand.components.len()),
                    ));
                }
                if hand.mean.len() != HAND_DIM {
                    return Err(SmplError::shape(
                        src,
                        format!("hands_mean{side}"),
                        "(45,)",
                        format!("({},)", hand.mean.len()),
                    ));
                }
                crate::model::check_finite(
                    src,
                    &format!("hands_components{side}"),
                    hand.components.iter(),
                )?;
                crate::model::check_finite(src, &format!("hands_mean{side}"), hand.mean.iter())?;
            }
        }
        if let Some(lmk) = &self.landmarks {
            check_indices(src, "lmk_faces_idx", &lmk.faces_idx, f)?;
            check_indices(src, "dynamic_lmk_faces_idx", &lmk.dynamic_faces_idx, f)?;
            if lmk.bary_coords.len() != lmk.faces_idx.len() {
                return Err(SmplError::shape(
                    src,
                    "lmk_bary_coords",
                    format!("({}, 3)", lmk.faces_idx.len()),
                    format!("({}, 3)", lmk.bary_coords.len()),
                ));
            }
            let (bins, c) = lmk.dynamic_shape;
            if lmk.dynamic_faces_idx.len() != bins * c || lmk.dynamic_bary_coords.len() != bins * c
            {
                return Err(SmplError::shape(
                    src,
                    "dynamic_lmk_bary_coords",
                    format!("({bins}, {c}, 3)"),
                    format!("{} points", lmk.dynamic_bary_coords.len()),
                ));
            }
        }
        if let Some(tc) = &self.tex_coords {
            if tc.ft.len() != f {
                return Err(SmplError::shape(
                    src,
                    "ft",
                    format!("({f}, 3)"),
                    format!("({}, 3)", tc.ft.len()),
                ));
            }
            let all: Vec<u32> = tc.ft.iter().flatten().copied().collect();
            check_indices(src, "ft", &all, tc.vt.len())?;
        }
        Ok(())
    }
}

/// Errors on the first index ≥ `len`.
fn check_indices(src: &str, key: &str, idx: &[u32], len: usize) -> Result<(), SmplError> {
    match idx.iter().find(|&&i| i as usize >= len) {
        Some(bad) => Err(SmplError::value(
            src,
            key,
            format!("index {bad} out of range for {len} entries"),
        )),
        None => Ok(()),
    }
}
