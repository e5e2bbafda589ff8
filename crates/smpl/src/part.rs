//! Sub-models: the first joints of a larger rig (e.g. the 22 body joints of SMPL+H), or the
//! first shape components.

use crate::error::SmplError;
use crate::family::Family;
use crate::model::Model;

impl Model {
    /// The model restricted to joints `0..num_joints`: the weights of every dropped joint move to
    /// its nearest kept ancestor, and its regressor row and pose blend shapes are dropped. With the
    /// dropped joints at rest, the result poses exactly like `self`.
    pub fn body_part(&self, num_joints: usize) -> Result<Model, SmplError> {
        let k = self.num_joints();
        if num_joints == 0 || num_joints > k {
            return Err(SmplError::value(
                &self.source,
                "joints",
                format!("cannot keep {num_joints} of {k} joints"),
            ));
        }
        let kept_ancestor = |mut j: usize| {
            while j >= num_joints {
                j = self.parents[j].expect("only the root has no parent, and it is kept");
            }
            j
        };
        let n = self.num_vertices();
        let mut weights = vec![0.0; n * num_joints];
        for v in 0..n {
            for j in 0..k {
                weights[v * num_joints + kept_ancestor(j)] += self.weights[v * k + j];
            }
        }
        let npf_old = self.num_pose_features();
        let npf = 9 * (num_joints - 1);
        let posedirs = self
            .posedirs
            .chunks_exact(npf_old.max(1))
            .flat_map(|row| &row[..npf])
            .copied()
            .collect();
        let model = Model {
            v_template: self.v_template.clone(),
            faces: self.faces.clone(),
            shapedirs: self.shapedirs.clone(),
            num_betas: self.num_betas,
            posedirs,
            j_regressor: self.j_regressor[..num_joints].to_vec(),
            weights,
            parents: self.parents[..num_joints].to_vec(),
            joint_names: self.joint_names[..num_joints].to_vec(),
            gender: self.gender,
            source: format!("{} (joints 0..{num_joints})", self.source),
            family: Family {
                hands: None,
                ..self.family.clone()
            },
        };
        model.validate()?;
        Ok(model)
    }

    /// The model with only its first `num_betas` shape components (columns of `shapedirs`);
    /// SMPL-X's expression columns are kept.
    pub fn first_betas(&self, num_betas: usize) -> Result<Model, SmplError> {
        let shape = self.num_shape_betas();
        if num_betas > shape {
            return Err(SmplError::value(
                &self.source,
                "num_betas",
                format!("cannot keep {num_betas} of {shape} shape components"),
            ));
        }
        let shapedirs = self
            .shapedirs
            .chunks_exact(self.num_betas.max(1))
            .flat_map(|row| row[..num_betas].iter().chain(&row[shape..]))
            .copied()
            .collect();
        Ok(Model {
            shapedirs,
            num_betas: num_betas + self.family.num_expression,
            ..self.clone()
        })
    }
}
