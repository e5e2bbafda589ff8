//! Rotations generic over [`Scalar`]: Rodrigues' formula, quaternions, 3×3 helpers.
//!
//! Matrices are `[S; 9]` row-major; quaternions are `[w, x, y, z]` (Hamilton, unit norm).

use crate::Scalar;

/// Below this squared angle the Taylor series replaces sin θ/θ and (1−cos θ)/θ²,
/// keeping derivatives exact and finite at θ = 0.
const SMALL_ANGLE_SQ: f64 = 1e-6;

/// Coefficients `(sin θ / θ, (1 − cos θ) / θ²)` as smooth functions of θ² = ‖r‖².
fn rodrigues_coeffs<S: Scalar>(theta_sq: S) -> (S, S) {
    if theta_sq.value() < SMALL_ANGLE_SQ {
        let t2 = theta_sq;
        let a = S::one() - t2 / 6.0 + t2 * t2 / 120.0;
        let b = S::from_f64(0.5) - t2 / 24.0 + t2 * t2 / 720.0;
        (a, b)
    } else {
        let theta = theta_sq.sqrt();
        (theta.sin() / theta, (S::one() - theta.cos()) / theta_sq)
    }
}

/// Rotation matrix of axis-angle vector `r` (angle = ‖r‖ radians):
/// `R = I + a [r]ₓ + b [r]ₓ²`, `a = sin θ/θ`, `b = (1 − cos θ)/θ²`.
pub fn rodrigues<S: Scalar>(r: &[S; 3]) -> [S; 9] {
    let [x, y, z] = *r;
    let (a, b) = rodrigues_coeffs(x * x + y * y + z * z);
    let (xx, yy, zz) = (x * x, y * y, z * z);
    let (xy, xz, yz) = (x * y, x * z, y * z);
    let one = S::one();
    [
        one - b * (yy + zz),
        b * xy - a * z,
        b * xz + a * y,
        b * xy + a * z,
        one - b * (xx + zz),
        b * yz - a * x,
        b * xz - a * y,
        b * yz + a * x,
        one - b * (xx + yy),
    ]
}

/// Rodrigues matrix and its Jacobian `∂R[k]/∂r[i]` (9 rows × 3 columns, row-major).
pub fn rodrigues_with_jacobian(r: [f64; 3]) -> ([f64; 9], [[f64; 3]; 9]) {
    let jets = crate::Jet::vars(r);
    let m = rodrigues(&jets);
    (m.map(|j| j.v), m.map(|j| j.d))
}

/// Axis-angle vector of a rotation matrix (inverse of [`rodrigues`]), angle in [0, π].
/// Not differentiable at θ = π where the axis sign is ambiguous.
pub fn axis_angle_from_matrix(m: &[f64; 9]) -> [f64; 3] {
    quat_to_axis_angle(&quat_from_matrix(m))
}

/// Unit quaternion `[w, x, y, z]` of axis-angle `r`.
pub fn quat_from_axis_angle<S: Scalar>(r: &[S; 3]) -> [S; 4] {
    let [x, y, z] = *r;
    let t2 = x * x + y * y + z * z;
    // sin(θ/2)/θ as a smooth function of θ².
    let (c, s) = if t2.value() < SMALL_ANGLE_SQ {
        (
            S::one() - t2 / 8.0 + t2 * t2 / 384.0,
            S::from_f64(0.5) - t2 / 48.0 + t2 * t2 / 3840.0,
        )
    } else {
        let theta = t2.sqrt();
        let half = theta * 0.5;
        (half.cos(), half.sin() / theta)
    };
    [c, x * s, y * s, z * s]
}

/// Axis-angle vector of a unit quaternion, angle in [0, π] (q and −q give the same).
pub fn quat_to_axis_angle(q: &[f64; 4]) -> [f64; 3] {
    let [mut w, mut x, mut y, mut z] = *q;
    if w < 0.0 {
        (w, x, y, z) = (-w, -x, -y, -z);
    }
    let s = (x * x + y * y + z * z).sqrt();
    if s < 1e-12 {
        return [2.0 * x, 2.0 * y, 2.0 * z];
    }
    let k = 2.0 * s.atan2(w) / s;
    [x * k, y * k, z * k]
}

/// Rotation matrix (row-major) of a unit quaternion.
pub fn quat_to_matrix<S: Scalar>(q: &[S; 4]) -> [S; 9] {
    let [w, x, y, z] = *q;
    let one = S::one();
    [
        one - (y * y + z * z) * 2.0,
        (x * y - w * z) * 2.0,
        (x * z + w * y) * 2.0,
        (x * y + w * z) * 2.0,
        one - (x * x + z * z) * 2.0,
        (y * z - w * x) * 2.0,
        (x * z - w * y) * 2.0,
        (y * z + w * x) * 2.0,
        one - (x * x + y * y) * 2.0,
    ]
}

/// Unit quaternion of a rotation matrix (Shepperd's method; w ≥ 0).
pub fn quat_from_matrix(m: &[f64; 9]) -> [f64; 4] {
    let tr = m[0] + m[4] + m[8];
    let q = if tr > 0.0 {
        let s = (tr + 1.0).sqrt() * 2.0;
        [
            0.25 * s,
            (m[7] - m[5]) / s,
            (m[2] - m[6]) / s,
            (m[3] - m[1]) / s,
        ]
    } else if m[0] > m[4] && m[0] > m[8] {
        let s = (1.0 + m[0] - m[4] - m[8]).sqrt() * 2.0;
        [
            (m[7] - m[5]) / s,
            0.25 * s,
            (m[1] + m[3]) / s,
            (m[2] + m[6]) / s,
        ]
    } else if m[4] > m[8] {
        let s = (1.0 + m[4] - m[0] - m[8]).sqrt() * 2.0;
        [
            (m[2] - m[6]) / s,
            (m[1] + m[3]) / s,
            0.25 * s,
            (m[5] + m[7]) / s,
        ]
    } else {
        let s = (1.0 + m[8] - m[0] - m[4]).sqrt() * 2.0;
        [
            (m[3] - m[1]) / s,
            (m[2] + m[6]) / s,
            (m[5] + m[7]) / s,
            0.25 * s,
        ]
    };
    let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    let sign = if q[0] < 0.0 { -1.0 } else { 1.0 };
    q.map(|v| sign * v / n)
}

/// Hamilton product `a ⊗ b` (apply b first, then a).
pub fn quat_mul<S: Scalar>(a: &[S; 4], b: &[S; 4]) -> [S; 4] {
    let [aw, ax, ay, az] = *a;
    let [bw, bx, by, bz] = *b;
    [
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    ]
}

/// Conjugate (= inverse for unit quaternions).
pub fn quat_conj<S: Scalar>(q: &[S; 4]) -> [S; 4] {
    [q[0], -q[1], -q[2], -q[3]]
}

/// Rotates point `p` by unit quaternion `q`.
pub fn quat_rotate<S: Scalar>(q: &[S; 4], p: &[S; 3]) -> [S; 3] {
    mat3_vec(&quat_to_matrix(q), p)
}

/// Product of two row-major 3×3 matrices.
pub fn mat3_mul<S: Scalar>(a: &[S; 9], b: &[S; 9]) -> [S; 9] {
    std::array::from_fn(|k| {
        let (i, j) = (k / 3, k % 3);
        a[3 * i] * b[j] + a[3 * i + 1] * b[3 + j] + a[3 * i + 2] * b[6 + j]
    })
}

/// Matrix–vector product `a · v` for a row-major 3×3 matrix.
pub fn mat3_vec<S: Scalar>(a: &[S; 9], v: &[S; 3]) -> [S; 3] {
    std::array::from_fn(|i| a[3 * i] * v[0] + a[3 * i + 1] * v[1] + a[3 * i + 2] * v[2])
}

/// Transpose of a row-major 3×3 matrix (= inverse for rotations).
pub fn mat3_transpose<S: Scalar>(a: &[S; 9]) -> [S; 9] {
    std::array::from_fn(|k| a[(k % 3) * 3 + k / 3])
}
