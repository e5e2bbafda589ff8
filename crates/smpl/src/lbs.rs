//! Linear blend skinning (eq 5.2/5.12): t'_i = Σ_k w_ki G'_k t_i.

use crate::real::Real;

/// Rest-relative transform G'_k as a row-major 3×4 matrix [R | t].
pub type Affine<T> = [T; 12];

/// Blends the transforms of a vertex's influences and applies the result to `p`.
#[inline]
pub fn skin_vertex<T: Real>(
    influences: &[(u32, T)],
    transforms: &[Affine<T>],
    p: [T; 3],
) -> [T; 3] {
    let m = blend(influences, transforms);
    apply(&m, p)
}

/// Σ_k w_k G'_k over the influences.
#[inline]
pub fn blend<T: Real>(influences: &[(u32, T)], transforms: &[Affine<T>]) -> Affine<T> {
    let mut m = [T::zero_impl(); 12];
    for &(j, w) in influences {
        let g = &transforms[j as usize];
        for (mi, &gi) in m.iter_mut().zip(g) {
            *mi += w * gi;
        }
    }
    m
}

/// [R | t] · [p; 1].
#[inline]
pub fn apply<T: Real>(m: &Affine<T>, p: [T; 3]) -> [T; 3] {
    [
        m[0] * p[0] + m[1] * p[1] + m[2] * p[2] + m[3],
        m[4] * p[0] + m[5] * p[1] + m[6] * p[2] + m[7],
        m[8] * p[0] + m[9] * p[1] + m[10] * p[2] + m[11],
    ]
}
