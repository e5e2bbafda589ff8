//! Body errors of the benchmarks: mean vertex distance (v2v) between two shapes at rest and
//! between two posed bodies, in metres.

use crate::kinematics::mean_distance;
use crate::{Betas, BodyParams, Model, Skinning, SmplError};

/// Mean vertex distance between the rest (T-pose) meshes of shapes `a` and `b` (metres); a
/// missing β component counts as 0 and one beyond the model's is ignored.
pub fn shape_v2v(model: &Model, a: &Betas, b: &Betas) -> f64 {
    let n = model.num_vertices();
    (0..n)
        .map(|v| {
            model
                .shaped_vertex(a, v)
                .distance(model.shaped_vertex(b, v))
        })
        .sum::<f64>()
        / n as f64
}

/// Mean vertex distance between two posed bodies (metres, LBS).
pub fn posed_v2v(model: &Model, a: &BodyParams, b: &BodyParams) -> Result<f64, SmplError> {
    let posed = |body| model.forward(body, Skinning::Lbs).map(|o| o.vertices);
    Ok(mean_distance(&posed(a)?, &posed(b)?))
}
