//! The SMPL model data Φ = {T̄, 𝒲, 𝒮, 𝒥, 𝒫} plus kinematic tree and metadata (thesis Sec 5.3).

use glam::DVec3;

use crate::error::SmplError;
use crate::family::{Family, ModelType};
use crate::points::flat;

/// Gender of a model file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Gender {
    /// Trained on (or built from) female bodies.
    Female,
    /// Trained on (or built from) male bodies.
    Male,
    /// Gender-neutral: trained on both.
    Neutral,
}

impl Gender {
    /// Lower-case name as used in file names ("female", "male", "neutral").
    pub fn as_str(self) -> &'static str {
        match self {
            Gender::Female => "female",
            Gender::Male => "male",
            Gender::Neutral => "neutral",
        }
    }

    /// Parses "female"/"f", "male"/"m", "neutral"/"n" (case-insensitive).
    pub fn parse(s: &str) -> Option<Gender> {
        match s.to_ascii_lowercase().as_str() {
            "female" | "f" => Some(Gender::Female),
            "male" | "m" => Some(Gender::Male),
            "neutral" | "n" => Some(Gender::Neutral),
            _ => None,
        }
    }
}

/// A skinned body model: `N` vertices, `F` faces, `K` joints, `num_betas` shape components.
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    /// Template T̄ in the rest pose θ*, `N` vertices (metres).
    pub v_template: Vec<DVec3>,
    /// Triangles, `F` of them, indices into the vertices.
    pub faces: Vec<[u32; 3]>,
    /// Shape blend shapes 𝒮, (3N, num_betas) row-major: `[(3v+c)*nb + b]`.
    pub shapedirs: Vec<f64>,
    /// Number of columns of `shapedirs`: shape coefficients |β|, then SMPL-X's expression
    /// coefficients ([`Family::num_expression`]).
    pub num_betas: usize,
    /// Pose blend shapes 𝒫, (3N, 9(K-1)) row-major: `[(3v+c)*9(K-1) + 9(k-1) + 3r + s]`; zeros allowed.
    pub posedirs: Vec<f64>,
    /// Joint regressor 𝒥: K sparse rows of (vertex, weight).
    pub j_regressor: Vec<Vec<(u32, f64)>>,
    /// Blend weights 𝒲, (N, K) row-major, rows sum to 1.
    pub weights: Vec<f64>,
    /// Kinematic tree: parent of each joint; the root (joint 0) is `None`, parents precede children.
    pub parents: Vec<Option<usize>>,
    /// One name per joint.
    pub joint_names: Vec<String>,
    /// The bodies the model was trained on (from the file name or its `gender` field).
    pub gender: Gender,
    /// Where the model came from (file path, "default", ...).
    pub source: String,
    /// SMPL+H / SMPL-X data: model type, expression columns, hand PCA, landmarks, UVs.
    pub family: Family,
}

/// Tolerance on blend-weight row sums.
const WEIGHT_SUM_TOL: f64 = 1e-3;

impl Model {
    /// Number of vertices `N`.
    pub fn num_vertices(&self) -> usize {
        self.v_template.len()
    }

    /// Number of joints `K` (24 for SMPL, 52 for SMPL+H).
    pub fn num_joints(&self) -> usize {
        self.parents.len()
    }

    /// SMPL, SMPL+H or SMPL-X, by the kinematic tree (24, 52 or 55 joints).
    pub fn model_type(&self) -> ModelType {
        ModelType::of_joints(self.num_joints())
    }

    /// Number of shape coefficients, without SMPL-X's expression columns.
    pub fn num_shape_betas(&self) -> usize {
        self.num_betas - self.family.num_expression
    }

    /// Number of pose blend shapes, 9(K-1).
    pub fn num_pose_features(&self) -> usize {
        9 * self.num_joints().saturating_sub(1)
    }

    /// Validates `self` and returns it: the checked constructor for hand-assembled models.
    pub fn new(model: Model) -> Result<Model, SmplError> {
        model.validate()?;
        Ok(model)
    }

    /// Checks every size, index and value; errors name the field and expected vs found.
    pub fn validate(&self) -> Result<(), SmplError> {
        let src = self.source.as_str();
        let n = self.num_vertices();
        let k = self.num_joints();
        if n == 0 {
            return Err(SmplError::shape(src, "v_template", "(N>0, 3)", "(0, 3)"));
        }
        if k == 0 {
            return Err(SmplError::shape(src, "kintree_table", "(2, K>0)", "(2, 0)"));
        }
        let expect_len = |key: &str, len: usize, rows: usize, cols: usize| {
            if len == rows * cols {
                Ok(())
            } else {
                Err(SmplError::shape(
                    src,
                    key,
                    format!("({rows}, {cols}) = {} values", rows * cols),
                    format!("{len} values"),
                ))
            }
        };
        expect_len("shapedirs", self.shapedirs.len(), 3 * n, self.num_betas)?;
        expect_len(
            "posedirs",
            self.posedirs.len(),
            3 * n,
            self.num_pose_features(),
        )?;
        expect_len("weights", self.weights.len(), n, k)?;
        if self.j_regressor.len() != k {
            return Err(SmplError::shape(
                src,
                "J_regressor",
                format!("({k}, {n})"),
                format!("({}, {n})", self.j_regressor.len()),
            ));
        }
        if self.joint_names.len() != k {
            return Err(SmplError::shape(
                src,
                "joint_names",
                format!("({k},)"),
                format!("({},)", self.joint_names.len()),
            ));
        }
        self.family
            .validate(src, self.faces.len(), k, self.num_betas)?;
        check_finite(src, "v_template", flat(&self.v_template).iter())?;
        check_finite(src, "shapedirs", self.shapedirs.iter())?;
        check_finite(src, "posedirs", self.posedirs.iter())?;
        check_finite(src, "weights", self.weights.iter())?;
        for (f, face) in self.faces.iter().enumerate() {
            if let Some(&bad) = face.iter().find(|&&i| i as usize >= n) {
                return Err(SmplError::value(
                    src,
                    "f",
                    format!("face {f} references vertex {bad}, but there are {n} vertices"),
                ));
            }
        }
        for (j, row) in self.j_regressor.iter().enumerate() {
            for &(v, w) in row {
                if v as usize >= n || !w.is_finite() {
                    return Err(SmplError::value(
                        src,
                        "J_regressor",
                        format!("row {j} has entry (vertex {v}, weight {w}); need vertex < {n} and a finite weight"),
                    ));
                }
            }
        }
        for (j, p) in self.parents.iter().enumerate() {
            match (j, p) {
                (0, None) => {}
                (0, Some(p)) => {
                    return Err(SmplError::value(
                        src,
                        "kintree_table",
                        format!("joint 0 must be the root, found parent {p}"),
                    ))
                }
                (_, Some(p)) if *p < j => {}
                (_, p) => {
                    return Err(SmplError::value(
                        src,
                        "kintree_table",
                        format!("joint {j} has parent {p:?}; need a parent index < {j}"),
                    ))
                }
            }
        }
        for (v, row) in self.weights.chunks_exact(k).enumerate() {
            let sum: f64 = row.iter().sum();
            if (sum - 1.0).abs() > WEIGHT_SUM_TOL {
                return Err(SmplError::value(
                    src,
                    "weights",
                    format!("row {v} sums to {sum}, expected 1"),
                ));
            }
        }
        Ok(())
    }

    /// Joint-to-rest-pose regression J = 𝒥 V for any rest mesh `verts` (N).
    pub fn regress_joints(&self, verts: &[DVec3]) -> Vec<DVec3> {
        regress(&self.j_regressor, verts)
    }
}

/// J = 𝒥 V for any sparse regressor (K rows of (vertex, weight)) and vertices `verts`.
pub fn regress(regressor: &[Vec<(u32, f64)>], verts: &[DVec3]) -> Vec<DVec3> {
    regressor
        .iter()
        .map(|row| {
            row.iter()
                .fold(DVec3::ZERO, |j, &(v, w)| j + w * verts[v as usize])
        })
        .collect()
}

/// Errors on the first non-finite value of `values`.
pub(crate) fn check_finite<'a>(
    file: &str,
    key: &str,
    values: impl Iterator<Item = &'a f64>,
) -> Result<(), SmplError> {
    for (i, x) in values.enumerate() {
        if !x.is_finite() {
            return Err(SmplError::value(
                file,
                key,
                format!("value {i} is {x}, expected a finite number"),
            ));
        }
    }
    Ok(())
}
