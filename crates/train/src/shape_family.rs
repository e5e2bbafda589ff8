//! The linear shape family spanned by the macro targets: for target weights w, body vertices
//! x(w) = base + Dᵀw and joint-cube centres j(w) = base_J + D_Jᵀw (all in metres).

use crate::error::{Result, TrainError};
use crate::makehuman::{Assets, Factor, MacroParams};
use crate::skeleton::JOINT_CUBES;
use bodykit_smpl::joints::NUM_JOINTS;
use bodykit_smpl::points::flat;
use faer::Mat;
use glam::DVec3;

/// Dense base shape and target offsets restricted to the body vertices and the 24 joint cubes.
pub struct ShapeFamily {
    /// Number of body vertices N.
    pub num_vertices: usize,
    /// Base body vertices, 3N, `[3v + c]`.
    pub base: Vec<f64>,
    /// Base joint-cube centres, 3·24.
    pub base_joints: Vec<f64>,
    /// Target offsets of the body, T × 3N (one row per target).
    pub targets: Mat<f64>,
    /// Target offsets of the joint-cube centres, T × 72.
    pub target_joints: Mat<f64>,
    /// Factors of each kept target (row of `targets`).
    pub factors: Vec<Vec<Factor>>,
    /// File names of the kept targets.
    pub names: Vec<String>,
}

impl ShapeFamily {
    /// Gathers the body part and joint centres of every target that moves anything.
    pub fn new(assets: &Assets) -> Result<ShapeFamily> {
        let n = assets.mesh.body_vertex_count();
        let cubes: Vec<&[u32]> = JOINT_CUBES
            .iter()
            .map(|c| assets.groups.get(c))
            .collect::<Result<_>>()?;
        let body = assets.groups.get("body")?;
        if body.len() != n || body.iter().enumerate().any(|(i, &v)| v as usize != i) {
            return Err(TrainError::malformed(
                assets
                    .dir
                    .join("mesh_metadata/basemesh_vertex_groups.json.gz"),
                None,
                format!("group `body` is not the vertices 0..{n} the body faces use"),
            ));
        }
        let centre = |pos: &dyn Fn(u32) -> DVec3, cube: &[u32]| {
            cube.iter()
                .fold(DVec3::ZERO, |c, &v| c + pos(v) / cube.len() as f64)
        };
        let verts = &assets.mesh.vertices;
        let base = flat(&verts[..n]).to_vec();
        let base_joints: Vec<DVec3> = cubes
            .iter()
            .map(|c| centre(&|v| verts[v as usize], c))
            .collect();
        let base_joints = flat(&base_joints).to_vec();

        let moving: Vec<_> = assets
            .targets
            .iter()
            .filter(|t| t.target.offsets.iter().any(|(_, d)| *d != DVec3::ZERO))
            .collect();
        let mut targets = Mat::zeros(moving.len(), 3 * n);
        let mut target_joints = Mat::zeros(moving.len(), 3 * NUM_JOINTS);
        let mut dense = vec![DVec3::ZERO; verts.len()];
        for (t, mt) in moving.iter().enumerate() {
            dense.fill(DVec3::ZERO);
            for &(v, d) in &mt.target.offsets {
                dense[v as usize] = d;
            }
            for (v, d) in dense[..n].iter().enumerate() {
                (0..3).for_each(|c| targets[(t, 3 * v + c)] = d[c]);
            }
            for (j, cube) in cubes.iter().enumerate() {
                let c = centre(&|v| dense[v as usize], cube);
                (0..3).for_each(|k| target_joints[(t, 3 * j + k)] = c[k]);
            }
        }
        Ok(ShapeFamily {
            num_vertices: n,
            base,
            base_joints,
            targets,
            target_joints,
            factors: moving.iter().map(|t| t.factors.clone()).collect(),
            names: moving.iter().map(|t| t.name.clone()).collect(),
        })
    }

    /// Number of targets T.
    pub fn num_targets(&self) -> usize {
        self.targets.nrows()
    }

    /// Target weights of each parameter set, S × T.
    pub fn weights(&self, params: &[MacroParams]) -> Mat<f64> {
        Mat::from_fn(params.len(), self.num_targets(), |s, t| {
            self.factors[t]
                .iter()
                .map(|&f| params[s].factor(f))
                .product()
        })
    }

    /// Body vertices of each row of `w`, S × 3N.
    pub fn vertices(&self, w: &Mat<f64>) -> Mat<f64> {
        add_rows(&self.base, w * &self.targets)
    }

    /// Joint-cube centres of each row of `w`, S × 72.
    pub fn joints(&self, w: &Mat<f64>) -> Mat<f64> {
        add_rows(&self.base_joints, w * &self.target_joints)
    }
}

/// `m` with `row` added to every row.
fn add_rows(row: &[f64], mut m: Mat<f64>) -> Mat<f64> {
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            m[(i, j)] += row[j];
        }
    }
    m
}
