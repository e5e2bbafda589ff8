//! Dual-quaternion blend skinning (Kavan et al. 2008, thesis Sec 5.3): blend unit dual
//! quaternions of the G'_k, normalise, apply — the blend is always rigid.

use bodykit_autodiff::rotation;
use glam::{DMat3, DVec3};

use crate::kinematics::row_major;
use crate::real::Real;

/// Unit dual quaternion q₀ + ε q_ε as [w, x, y, z, w_ε, x_ε, y_ε, z_ε].
pub type DualQuat<T> = [T; 8];

/// Dual quaternion of the rigid transform x ↦ R x + t.
pub fn from_rigid(r: &DMat3, t: DVec3) -> DualQuat<f64> {
    let q = rotation::quat_from_matrix(&row_major(r));
    // q_ε = ½ (0, t) q₀
    let [w, x, y, z] = q;
    let qe = [
        -0.5 * (t[0] * x + t[1] * y + t[2] * z),
        0.5 * (t[0] * w + t[1] * z - t[2] * y),
        0.5 * (-t[0] * z + t[1] * w + t[2] * x),
        0.5 * (t[0] * y - t[1] * x + t[2] * w),
    ];
    [w, x, y, z, qe[0], qe[1], qe[2], qe[3]]
}

/// Blends the influences' dual quaternions (antipodality resolved against the heaviest one),
/// normalises and applies the rigid result to `p`. Generic over [`Real`] (f32 batches, f64
/// single bodies), which glam's vectors are not, so points are `[T; 3]` here.
#[inline]
pub fn skin_vertex<T: Real>(influences: &[(u32, T)], dqs: &[DualQuat<T>], p: [T; 3]) -> [T; 3] {
    let zero = T::zero_impl();
    let Some(&(pivot, _)) = influences
        .iter()
        .max_by(|a, b| a.1.partial_cmp(&b.1).unwrap_or(core::cmp::Ordering::Equal))
    else {
        return p;
    };
    let q_pivot = &dqs[pivot as usize];
    let mut b = [zero; 8];
    for &(j, w) in influences {
        let q = &dqs[j as usize];
        let d = q[0] * q_pivot[0] + q[1] * q_pivot[1] + q[2] * q_pivot[2] + q[3] * q_pivot[3];
        let w = if d < zero { -w } else { w };
        for (bi, &qi) in b.iter_mut().zip(q) {
            *bi += w * qi;
        }
    }
    let n2 = b[0] * b[0] + b[1] * b[1] + b[2] * b[2] + b[3] * b[3];
    let inv = T::one_impl() / Real::sqrt(n2);
    let [w0, x0, y0, z0, we, xe, ye, ze] = b.map(|x| x * inv);
    // Rotation: p + 2 v × (v × p + w p), v = (x0, y0, z0).
    let v = [x0, y0, z0];
    let c1 = cross(v, p);
    let inner = [c1[0] + w0 * p[0], c1[1] + w0 * p[1], c1[2] + w0 * p[2]];
    let c2 = cross(v, inner);
    // Translation: 2 (w0 v_ε − w_ε v + v × v_ε).
    let ve = [xe, ye, ze];
    let c3 = cross(v, ve);
    let two = T::from_f64(2.0);
    core::array::from_fn(|i| p[i] + two * c2[i] + two * (w0 * ve[i] - we * v[i] + c3[i]))
}

#[inline]
fn cross<T: Real>(a: [T; 3], b: [T; 3]) -> [T; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
