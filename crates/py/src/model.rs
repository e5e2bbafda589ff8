//! `bodykit._native.Model`: a loaded body model (SMPL, SMPL+H or SMPL-X) with its hand options,
//! its batched f32/f64 evaluators and its Jacobian model, prepared once and kept with it.

use std::borrow::Cow;
use std::sync::OnceLock;

use bodykit_smpl::export::{self, ParamsExport, Up};
use bodykit_smpl::family_params::KEYWORDS;
use bodykit_smpl::measure::{measure, measure_shape};
use bodykit_smpl::{
    BatchModel, BatchOutput, BodyParams, FamilyParams, HandOptions, JacobianModel, Model, Params,
    Real, Skinning,
};
use glam::DVec3;
use numpy::PyArrayDyn;
use pyo3::prelude::*;
use self_cell::self_cell;

use crate::arrays::{batch_size, to_numpy, Floats, Table};
use crate::errors::{model_error, parameter_error, ParameterError};

/// What a model is evaluated with, each prepared on first use.
struct Evaluators<'a> {
    f32: OnceLock<BatchModel<'a, f32>>,
    f64: OnceLock<BatchModel<'a, f64>>,
    jacobian: OnceLock<JacobianModel<'a>>,
}

self_cell!(
    /// The model and the evaluators that borrow it.
    struct Prepared {
        owner: Model,
        #[not_covariant]
        dependent: Evaluators,
    }
);

/// A body model (SMPL, SMPL+H or SMPL-X) loaded from a file or built in, with smplx's hand
/// options for its hand keywords.
#[pyclass(frozen, module = "bodykit._native")]
pub struct NativeModel {
    prepared: Prepared,
    hands: HandOptions,
}

/// A float64 numpy array.
type F64Array<'py> = Bound<'py, PyArrayDyn<f64>>;

/// smplx's keyword arrays in [`KEYWORDS`] order (`betas`, `global_orient`, `body_pose`,
/// `left_hand_pose`, `right_hand_pose`, `jaw_pose`, `leye_pose`, `reye_pose`, `expression`,
/// `transl`), passed as one tuple (each may be `None`).
#[derive(FromPyObject)]
pub struct SmplxArgs<'py>([Option<Bound<'py, PyAny>>; KEYWORDS.len()]);

/// B bodies' parameters as the evaluators take them: `betas` (B, nb), `poses` (B, 3K),
/// `trans` (B, 3).
struct Batch {
    b: usize,
    nb: usize,
    betas: Vec<f64>,
    poses: Vec<f64>,
    trans: Vec<f64>,
}

fn parse_skinning(name: &str) -> PyResult<Skinning> {
    match name {
        "lbs" => Ok(Skinning::Lbs),
        "dqbs" => Ok(Skinning::Dqbs),
        _ => Err(ParameterError::new_err(format!(
            "skinning {name:?}: expected \"lbs\" or \"dqbs\""
        ))),
    }
}

impl NativeModel {
    fn model(&self) -> &Model {
        self.prepared.borrow_owner()
    }

    /// Reads smplx's keywords (each optional; missing ones are zeros, single rows broadcast)
    /// into one batch, each body mapped by [`FamilyParams::body_params`] under the model's
    /// hand options. β keeps the columns given: the `betas`, or all shape columns and the
    /// `expression` ones given.
    fn batch(&self, params: &SmplxArgs<'_>) -> PyResult<Batch> {
        let m = self.model();
        let tables = KEYWORDS
            .iter()
            .zip(&params.0)
            .map(|(&name, obj)| {
                let width = matches!(name, "global_orient" | "transl").then_some(3);
                optional_table(name, obj.as_ref(), width)
            })
            .collect::<PyResult<Vec<_>>>()?;
        let b = batch_size(&tables.iter().flatten().collect::<Vec<_>>());
        let width = |name: &str| {
            let i = KEYWORDS.iter().position(|&k| k == name).expect("a keyword");
            tables[i].as_ref().map(|t| t.width)
        };
        let nb = width("betas").unwrap_or(0);
        if nb > m.num_shape_betas() {
            return Err(ParameterError::new_err(format!(
                "`betas` has {nb} coefficients but the model has {}",
                m.num_shape_betas()
            )));
        }
        let nb = width("expression").map_or(nb, |e| m.num_shape_betas() + e);
        let columns = tables
            .iter()
            .map(|t| rows(t, b))
            .collect::<PyResult<Vec<_>>>()?;
        let mut batch = Batch {
            b,
            nb,
            betas: Vec::with_capacity(b * nb),
            poses: Vec::with_capacity(b * 3 * m.num_joints()),
            trans: Vec::with_capacity(b * 3),
        };
        for i in 0..b {
            let mut row = columns.iter().map(|c| {
                c.as_ref().map_or_else(Vec::new, |c| {
                    let w = c.len() / b;
                    c[i * w..(i + 1) * w].to_vec()
                })
            });
            let mut next = || row.next().expect("one column per keyword");
            let body = FamilyParams {
                betas: next(),
                global_orient: next(),
                body_pose: next(),
                left_hand_pose: next(),
                right_hand_pose: next(),
                jaw_pose: next(),
                leye_pose: next(),
                reye_pose: next(),
                expression: next(),
                transl: DVec3::from_slice(&[next(), vec![0.0; 3]].concat()),
            };
            let p = body.body_params(m, &self.hands).map_err(parameter_error)?;
            batch.betas.extend_from_slice(&p.betas[..nb]);
            batch.poses.extend_from_slice(&p.pose);
            batch.trans.extend_from_slice(&p.trans.to_array());
        }
        Ok(batch)
    }

    /// The one body of `params`, for a call (`what`) that takes a single body.
    fn one_body(&self, params: &SmplxArgs<'_>, what: &str) -> PyResult<BodyParams> {
        let batch = self.batch(params)?;
        if batch.b != 1 {
            return Err(ParameterError::new_err(format!(
                "{what} takes one body, got a batch of {}",
                batch.b
            )));
        }
        Ok(Self::body(&batch, 0))
    }

    /// Body `i` of `batch`.
    fn body(batch: &Batch, i: usize) -> BodyParams {
        let k3 = batch.poses.len() / batch.b;
        BodyParams::new(
            batch.betas[i * batch.nb..(i + 1) * batch.nb].to_vec(),
            batch.poses[i * k3..(i + 1) * k3].to_vec(),
            DVec3::from_slice(&batch.trans[3 * i..3 * i + 3]),
        )
    }
}

/// An optional table argument ([`Table::new`]).
fn optional_table<'py>(
    name: &'static str,
    obj: Option<&Bound<'py, PyAny>>,
    width: Option<usize>,
) -> PyResult<Option<Table<'py>>> {
    obj.map(|o| Table::new(name, o, width)).transpose()
}

/// An optional table's rows for a batch of `b` ([`Table::batch`]).
fn rows<'t>(table: &'t Option<Table<'_>>, b: usize) -> PyResult<Option<Cow<'t, [f64]>>> {
    table.as_ref().map(|t| t.batch(b)).transpose()
}

/// A forward pass's output in either precision.
enum Posed {
    F32(BatchOutput<f32>),
    F64(BatchOutput<f64>),
}

/// Posed arrays as numpy arrays, without a copy: vertices (B, N, 3), joints (B, K, 3) and, for
/// a model with face landmarks, the landmarks (B, L, 3).
type PosedArrays<'py> = (
    Bound<'py, PyAny>,
    Bound<'py, PyAny>,
    Option<Bound<'py, PyAny>>,
);

/// The [`PosedArrays`] of `out`, B bodies of `model`.
fn posed_arrays<'py, T: Real + numpy::Element>(
    py: Python<'py>,
    model: &Model,
    out: BatchOutput<T>,
    b: usize,
) -> PyResult<PosedArrays<'py>> {
    let (n, k) = (model.num_vertices(), model.num_joints());
    let landmarks = match &model.family.landmarks {
        Some(lmk) => {
            let mut points = Vec::with_capacity(b * 3 * lmk.faces_idx.len());
            for posed in out.vertices.chunks_exact(3 * n) {
                let v: Vec<DVec3> = posed
                    .chunks_exact(3)
                    .map(|p| DVec3::new(p[0].to_f64(), p[1].to_f64(), p[2].to_f64()))
                    .collect();
                let body = lmk.points(&model.faces, &v);
                points.extend(body.iter().flat_map(|p| p.to_array().map(T::from_f64)));
            }
            let l = lmk.faces_idx.len();
            Some(to_numpy(py, points, &[b, l, 3])?.into_any())
        }
        None => None,
    };
    Ok((
        to_numpy(py, out.vertices, &[b, n, 3])?.into_any(),
        to_numpy(py, out.joints, &[b, k, 3])?.into_any(),
        landmarks,
    ))
}

/// Posed vertices of `batch` in `T` with the evaluator `cell` holds (prepared on first use).
fn forward_with<'a, T: Real>(
    cell: &OnceLock<BatchModel<'a, T>>,
    model: &'a Model,
    batch: &Batch,
    skinning: Skinning,
) -> PyResult<BatchOutput<T>> {
    cell.get_or_init(|| BatchModel::new(model))
        .forward(&batch.betas, batch.nb, &batch.poses, &batch.trans, skinning)
        .map_err(model_error)
}

#[pymethods]
impl NativeModel {
    /// Loads `model`: "default", "default-female", "default-male" or a .pkl/.npz path; hand
    /// keywords are read under smplx's `use_pca`, `num_pca_comps` and `flat_hand_mean`.
    #[new]
    #[pyo3(signature = (model, use_pca, num_pca_comps, flat_hand_mean))]
    fn new(
        py: Python<'_>,
        model: &str,
        use_pca: bool,
        num_pca_comps: usize,
        flat_hand_mean: bool,
    ) -> PyResult<Self> {
        let loaded = py.detach(|| Model::load(model)).map_err(model_error)?;
        Ok(NativeModel {
            prepared: Prepared::new(loaded, |_| Evaluators {
                f32: OnceLock::new(),
                f64: OnceLock::new(),
                jacobian: OnceLock::new(),
            }),
            hands: HandOptions {
                use_pca,
                num_pca_comps,
                flat_hand_mean,
            },
        })
    }

    /// Shape coefficients (without SMPL-X's expression coefficients), as smplx's `num_betas`.
    #[getter]
    fn num_betas(&self) -> usize {
        self.model().num_shape_betas()
    }

    #[getter]
    fn num_expression_coeffs(&self) -> usize {
        self.model().family.num_expression
    }

    /// "smpl", "smplh" or "smplx".
    #[getter]
    fn model_type(&self) -> &'static str {
        self.model().model_type().as_str()
    }

    #[getter]
    fn num_vertices(&self) -> usize {
        self.model().num_vertices()
    }

    #[getter]
    fn num_joints(&self) -> usize {
        self.model().num_joints()
    }

    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.model().joint_names.clone()
    }

    /// Parent of each joint, -1 for the root.
    #[getter]
    fn parents(&self) -> Vec<i64> {
        let parents = &self.model().parents;
        parents.iter().map(|p| p.map_or(-1, |p| p as i64)).collect()
    }

    #[getter]
    fn gender(&self) -> &'static str {
        self.model().gender.as_str()
    }

    #[getter]
    fn source(&self) -> String {
        self.model().source.clone()
    }

    /// Triangles (F, 3) int64.
    #[getter]
    fn faces<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<i64>>> {
        let faces = &self.model().faces;
        let flat = faces.iter().flatten().map(|&i| i64::from(i)).collect();
        to_numpy(py, flat, &[faces.len(), 3])
    }

    /// Rest template (N, 3) float64.
    #[getter]
    fn v_template<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let v = &self.model().v_template;
        to_numpy(py, bodykit_smpl::points::flat(v).to_vec(), &[v.len(), 3])
    }

    /// Shape blend shapes (N, 3, num_betas) float64.
    #[getter]
    fn shapedirs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let m = self.model();
        to_numpy(py, m.shapedirs.clone(), &[m.num_vertices(), 3, m.num_betas])
    }

    /// Joint regressor (K, N) float64, dense.
    #[getter]
    fn j_regressor<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let m = self.model();
        let n = m.num_vertices();
        let mut dense = vec![0.0; m.num_joints() * n];
        for (row, weights) in dense.chunks_exact_mut(n).zip(&m.j_regressor) {
            for &(v, w) in weights {
                row[v as usize] += w;
            }
        }
        to_numpy(py, dense, &[m.num_joints(), n])
    }

    /// Posed [`PosedArrays`] in float64 when `double`, else float32.
    #[pyo3(signature = (params, skinning, double))]
    fn forward<'py>(
        &self,
        py: Python<'py>,
        params: SmplxArgs<'py>,
        skinning: &str,
        double: bool,
    ) -> PyResult<PosedArrays<'py>> {
        let skinning = parse_skinning(skinning)?;
        let batch = self.batch(&params)?;
        let posed = py.detach(|| {
            self.prepared.with_dependent(|model, e| {
                Ok::<_, PyErr>(match double {
                    true => Posed::F64(forward_with(&e.f64, model, &batch, skinning)?),
                    false => Posed::F32(forward_with(&e.f32, model, &batch, skinning)?),
                })
            })
        })?;
        match posed {
            Posed::F32(out) => posed_arrays(py, self.model(), out, batch.b),
            Posed::F64(out) => posed_arrays(py, self.model(), out, batch.b),
        }
    }

    /// One body's posed vertices (n, 3) and their LBS Jacobian (3n, nb + 3K + 3), columns
    /// `[betas | pose | trans]`, for the vertices `vertices` (all when `None`).
    #[pyo3(signature = (params, vertices))]
    fn jacobian<'py>(
        &self,
        py: Python<'py>,
        params: SmplxArgs<'py>,
        vertices: Option<Vec<u32>>,
    ) -> PyResult<(F64Array<'py>, F64Array<'py>)> {
        let body = self.one_body(&params, "jacobian")?;
        let (out, jac) = py
            .detach(|| {
                self.prepared.with_dependent(|model, e| {
                    e.jacobian
                        .get_or_init(|| JacobianModel::new(model))
                        .forward_jacobian(&body, vertices.as_deref())
                })
            })
            .map_err(model_error)?;
        let n = out.vertices.len();
        let cols = jac.len() / (3 * n).max(1);
        Ok((
            to_numpy(
                py,
                bodykit_smpl::points::flat(&out.vertices).to_vec(),
                &[n, 3],
            )?,
            to_numpy(py, jac, &[3 * n, cols])?,
        ))
    }

    /// Vector-Jacobian products of B bodies under LBS: for `grad_vertices` (B, N, 3), the
    /// gradients (betas (B, nb), pose (B, 3K), trans (B, 3)) of Σ grad·vertices.
    #[pyo3(signature = (params, grad_vertices))]
    fn vjp<'py>(
        &self,
        py: Python<'py>,
        params: SmplxArgs<'py>,
        grad_vertices: &Bound<'py, PyAny>,
    ) -> PyResult<[Bound<'py, PyArrayDyn<f64>>; 3]> {
        let batch = self.batch(&params)?;
        let n3 = 3 * self.model().num_vertices();
        let grad = Floats::new("grad_vertices", grad_vertices)?;
        let grad = grad.values();
        if grad.len() != batch.b * n3 {
            return Err(ParameterError::new_err(format!(
                "`grad_vertices` has {} numbers, expected {} bodies x {n3}",
                grad.len(),
                batch.b
            )));
        }
        let (nb, k3) = (batch.nb, batch.poses.len() / batch.b);
        let cols = nb + k3 + 3;
        let products = py
            .detach(|| {
                self.prepared.with_dependent(|model, e| {
                    let jm = e.jacobian.get_or_init(|| JacobianModel::new(model));
                    let mut jac = Vec::new();
                    let mut out = vec![0.0; batch.b * cols];
                    for (i, dst) in out.chunks_exact_mut(cols).enumerate() {
                        jm.forward_jacobian_into(&Self::body(&batch, i), None, &mut jac)?;
                        let g = &grad[i * n3..(i + 1) * n3];
                        for (row, &gr) in jac.chunks_exact(cols).zip(g) {
                            for (d, &j) in dst.iter_mut().zip(row) {
                                *d += gr * j;
                            }
                        }
                    }
                    Ok(out)
                })
            })
            .map_err(|e: bodykit_smpl::SmplError| model_error(e))?;
        let column = |lo: usize, w: usize| -> PyResult<_> {
            let v = products
                .chunks_exact(cols)
                .flat_map(|r| r[lo..lo + w].to_vec())
                .collect();
            to_numpy(py, v, &[batch.b, w])
        };
        Ok([column(0, nb)?, column(nb, k3)?, column(nb + k3, 3)?])
    }

    /// Writes the bodies to `path` (.obj/.ply: one frame; .glb/.gltf: animated, or static
    /// for `frame` or one body) as `bodykit export` does.
    #[pyo3(signature = (path, params, fps, frame, pose_correctives, up))]
    #[allow(clippy::too_many_arguments)]
    fn export<'py>(
        &self,
        py: Python<'py>,
        path: std::path::PathBuf,
        params: SmplxArgs<'py>,
        fps: Option<f64>,
        frame: Option<usize>,
        pose_correctives: bool,
        up: &str,
    ) -> PyResult<()> {
        let up: Up = up.parse().map_err(ParameterError::new_err)?;
        let batch = self.batch(&params)?;
        let params = Params {
            num_betas: batch.nb,
            pose_dim: batch.poses.len() / batch.b,
            trans: batch.trans.chunks_exact(3).map(DVec3::from_slice).collect(),
            betas: batch.betas,
            poses: batch.poses,
            framerate: fps,
            source: "parameters".into(),
        };
        let options = ParamsExport {
            fps,
            frame,
            pose_correctives,
            up,
        };
        py.detach(|| export::write_params(self.model(), &params, &path, &options))
            .map(drop)
            .map_err(model_error)
    }

    /// Body measurements (cm) of one body as JSON, posed, or in the rest pose (`rest_pose`,
    /// as `bodykit measure --rest-pose`).
    #[pyo3(signature = (params, rest_pose))]
    fn measure<'py>(
        &self,
        py: Python<'py>,
        params: SmplxArgs<'py>,
        rest_pose: bool,
    ) -> PyResult<String> {
        let body = self.one_body(&params, "measure")?;
        let model = self.model();
        let m = py
            .detach(|| {
                if rest_pose {
                    measure_shape(model, &body.betas)
                } else {
                    let out = model.forward(&body, Skinning::Lbs)?;
                    measure(&out.vertices, &model.faces, &out.joints)
                }
            })
            .map_err(model_error)?;
        serde_json::to_string(&m).map_err(model_error)
    }
}
