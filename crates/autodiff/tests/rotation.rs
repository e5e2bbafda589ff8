//! Rotation helpers: orthonormality, round trips, agreement between representations,
//! and derivatives at and near θ = 0 against finite differences.

use bodykit_autodiff::rotation::*;
use bodykit_autodiff::{compare, fd_jacobian};
use proptest::prelude::*;

fn assert_rotation(m: &[f64; 9]) {
    let mtm = mat3_mul(&mat3_transpose(m), m);
    for (k, v) in mtm.iter().enumerate() {
        let want = if k % 4 == 0 { 1.0 } else { 0.0 };
        assert!((v - want).abs() < 1e-12, "{mtm:?}");
    }
    let det = m[0] * (m[4] * m[8] - m[5] * m[7]) - m[1] * (m[3] * m[8] - m[5] * m[6])
        + m[2] * (m[3] * m[7] - m[4] * m[6]);
    assert!((det - 1.0).abs() < 1e-12);
}

proptest! {
    #[test]
    fn rodrigues_properties(x in -2.0f64..2.0, y in -2.0f64..2.0, z in -2.0f64..2.0) {
        let r = [x, y, z];
        let m = rodrigues(&r);
        assert_rotation(&m);
        // The axis is fixed by the rotation.
        let axis = mat3_vec(&m, &r);
        for k in 0..3 { prop_assert!((axis[k] - r[k]).abs() < 1e-12); }
        // Quaternion path agrees, and the inverse recovers r (angle < π here).
        let q = quat_from_axis_angle(&r);
        let mq = quat_to_matrix(&q);
        for k in 0..9 { prop_assert!((m[k] - mq[k]).abs() < 1e-12); }
        let theta = (x * x + y * y + z * z).sqrt();
        prop_assume!(theta < 3.1);
        let back = axis_angle_from_matrix(&m);
        for k in 0..3 { prop_assert!((back[k] - r[k]).abs() < 1e-9); }
        // Derivatives.
        let (_, jac) = rodrigues_with_jacobian(r);
        let flat: Vec<f64> = jac.iter().flatten().copied().collect();
        let fd = fd_jacobian(|v| rodrigues(&[v[0], v[1], v[2]]).to_vec(), &r, 1e-6);
        prop_assert!(compare(&flat, &fd).max_abs < 1e-7);
    }

    #[test]
    fn quaternion_product_composes_rotations(a in proptest::array::uniform3(-1.5f64..1.5), b in proptest::array::uniform3(-1.5f64..1.5)) {
        let (qa, qb) = (quat_from_axis_angle(&a), quat_from_axis_angle(&b));
        let m1 = quat_to_matrix(&quat_mul(&qa, &qb));
        let m2 = mat3_mul(&rodrigues(&a), &rodrigues(&b));
        for k in 0..9 { prop_assert!((m1[k] - m2[k]).abs() < 1e-12); }
        let p = [0.3, -1.0, 2.0];
        let back = quat_rotate(&quat_conj(&qa), &quat_rotate(&qa, &p));
        for k in 0..3 { prop_assert!((back[k] - p[k]).abs() < 1e-12); }
        let qm = quat_from_matrix(&m2);
        let m3 = quat_to_matrix(&qm);
        for k in 0..9 { prop_assert!((m3[k] - m2[k]).abs() < 1e-12); }
    }
}

#[test]
fn rodrigues_derivative_is_exact_at_and_near_zero() {
    // At 0, ∂R/∂r_i is the generator [e_i]ₓ.
    let (m, jac) = rodrigues_with_jacobian([0.0; 3]);
    assert_eq!(m, [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]);
    for i in 0..3 {
        let mut e = [0.0; 3];
        e[i] = 1.0;
        // [e]ₓ row-major.
        let skew = [0.0, -e[2], e[1], e[2], 0.0, -e[0], -e[1], e[0], 0.0];
        for k in 0..9 {
            assert_eq!(jac[k][i], skew[k], "entry {k} of ∂R/∂r{i}");
        }
    }
    for r in [[1e-5, -2e-5, 3e-6], [1e-3, 0.0, 0.0], [2e-3, 1e-3, -1e-3]] {
        let (_, jac) = rodrigues_with_jacobian(r);
        let flat: Vec<f64> = jac.iter().flatten().copied().collect();
        let fd = fd_jacobian(|v| rodrigues(&[v[0], v[1], v[2]]).to_vec(), &r, 1e-7);
        assert!(compare(&flat, &fd).max_abs < 1e-8);
        assert_rotation(&rodrigues(&r));
    }
}

/// The Rodrigues formula smpl's kinematics carried before it called [`rodrigues`] (#18):
/// `I + a K + b K²` with a two-term series below θ² = 1e-12.
fn rodrigues_as_smpl_had_it(w: [f64; 3]) -> [f64; 9] {
    let theta2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2];
    let k = [[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]];
    let (a, b) = if theta2 < 1e-12 {
        (1.0 - theta2 / 6.0, 0.5 - theta2 / 24.0)
    } else {
        let theta = theta2.sqrt();
        (theta.sin() / theta, (1.0 - theta.cos()) / theta2)
    };
    std::array::from_fn(|e| {
        let (i, j) = (e / 3, e % 3);
        let k2: f64 = (0..3).map(|l| k[i][l] * k[l][j]).sum();
        a * k[i][j] + b * k2 + if i == j { 1.0 } else { 0.0 }
    })
}

#[test]
fn rodrigues_agrees_with_smpls_former_copy() {
    for scale in [0.0, 1e-9, 1e-7, 1e-5, 1e-3, 0.1, 1.0, 3.0] {
        for dir in [[1.0, 0.0, 0.0], [0.3, -0.5, 0.8], [-0.7, 0.2, 0.1]] {
            let w = dir.map(|d: f64| d * scale);
            let (got, want) = (rodrigues(&w), rodrigues_as_smpl_had_it(w));
            for (g, h) in got.iter().zip(&want) {
                assert!((g - h).abs() <= 1e-15, "{w:?}: {got:?} vs {want:?}");
            }
        }
    }
}
