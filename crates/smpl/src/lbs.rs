//! Linear blend skinning (eq 5.2/5.12): t'_i = Σ_k w_ki G'_k t_i.

use glam::{DAffine3, DVec3};

/// Blends the transforms of a vertex's influences and applies the result to `p`.
#[inline]
pub fn skin_vertex(influences: &[(u32, f64)], transforms: &[DAffine3], p: DVec3) -> DVec3 {
    blend(influences, transforms).transform_point3(p)
}

/// Σ_k w_k G'_k over the influences.
#[inline]
pub fn blend(influences: &[(u32, f64)], transforms: &[DAffine3]) -> DAffine3 {
    let mut m = DAffine3::ZERO;
    for &(j, w) in influences {
        let g = &transforms[j as usize];
        m.matrix3 += g.matrix3 * w;
        m.translation += g.translation * w;
    }
    m
}
