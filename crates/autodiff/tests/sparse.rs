//! Csr operations against dense reference arithmetic.

use bodykit_autodiff::{AutodiffError, Csr};
use proptest::prelude::*;

fn dense_matmul(a: &[f64], b: &[f64], m: usize, k: usize, n: usize) -> Vec<f64> {
    let mut c = vec![0.0; m * n];
    for i in 0..m {
        for l in 0..k {
            for j in 0..n {
                c[i * n + j] += a[i * k + l] * b[l * n + j];
            }
        }
    }
    c
}

fn sparse_dense(m: usize, n: usize) -> impl Strategy<Value = Vec<f64>> {
    proptest::collection::vec(prop_oneof![3 => Just(0.0), 2 => -5.0f64..5.0], m * n)
}

proptest! {
    #[test]
    fn products_match_dense(a in sparse_dense(4, 5), b in sparse_dense(5, 3), x in proptest::collection::vec(-2.0f64..2.0, 5)) {
        let sa = Csr::from_dense(4, 5, &a).unwrap();
        let sb = Csr::from_dense(5, 3, &b).unwrap();
        prop_assert_eq!(sa.to_dense(), a.clone());
        let c = sa.matmul(&sb).unwrap().to_dense();
        let want = dense_matmul(&a, &b, 4, 5, 3);
        for (u, v) in c.iter().zip(&want) { prop_assert!((u - v).abs() < 1e-12); }
        let ax = sa.mul_vec(&x).unwrap();
        let want = dense_matmul(&a, &x, 4, 5, 1);
        for (u, v) in ax.iter().zip(&want) { prop_assert!((u - v).abs() < 1e-12); }
        let y = [1.0, -2.0, 0.5, 3.0];
        let aty = sa.tr_mul_vec(&y).unwrap();
        let at = sa.transpose();
        prop_assert_eq!(at.transpose(), sa.clone());
        let want = at.mul_vec(&y).unwrap();
        for (u, v) in aty.iter().zip(&want) { prop_assert!((u - v).abs() < 1e-12); }
        let g = sa.gram().to_dense();
        let want = dense_matmul(&at.to_dense(), &a, 5, 4, 5);
        for (u, v) in g.iter().zip(&want) { prop_assert!((u - v).abs() < 1e-12); }
    }
}

/// A tall matrix (more rows than one parallel block) keeps every product exact.
#[test]
fn tall_matrix_products_match_dense_loops() {
    let (m, n) = (10_007, 6);
    let mut state = 12345u64;
    let dense: Vec<f64> = (0..m * n)
        .map(|_| {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let u = (state >> 11) as f64 / (1u64 << 53) as f64;
            if u < 0.4 {
                0.0
            } else {
                u - 0.7
            }
        })
        .collect();
    let a = Csr::from_dense(m, n, &dense).unwrap();
    a.validate().unwrap();
    assert_eq!(a.to_dense(), dense);
    assert_eq!(a.nnz(), dense.iter().filter(|v| **v != 0.0).count());
    let x: Vec<f64> = (0..n).map(|i| i as f64 - 2.5).collect();
    let y: Vec<f64> = (0..m).map(|i| ((i % 17) as f64 - 8.0) / 8.0).collect();
    let ax = a.mul_vec(&x).unwrap();
    let aty = a.tr_mul_vec(&y).unwrap();
    for r in 0..m {
        let want: f64 = (0..n).map(|c| dense[r * n + c] * x[c]).sum();
        assert!((ax[r] - want).abs() < 1e-12);
    }
    for c in 0..n {
        let want: f64 = (0..m).map(|r| dense[r * n + c] * y[r]).sum();
        assert!((aty[c] - want).abs() < 1e-9 * want.abs().max(1.0));
    }
}

#[test]
fn triplets_sum_duplicates_in_any_order() {
    let t = [(1, 2, 1.0), (0, 0, 2.0), (1, 2, 3.0), (1, 0, -1.0)];
    let m = Csr::from_triplets(2, 3, &t).unwrap();
    assert_eq!(m.to_dense(), vec![2.0, 0.0, 0.0, -1.0, 0.0, 4.0]);
    assert_eq!(m.nnz(), 3);
    assert_eq!(m.get(1, 2), 4.0);
    assert_eq!(
        Csr::new(2, 3, m.indptr.clone(), m.indices.clone(), m.values.clone()),
        Ok(m)
    );
}

#[test]
fn stacking_matches_dense_layout() {
    let a = Csr::from_dense(2, 2, &[1.0, 0.0, 0.0, 2.0]).unwrap();
    let b = Csr::from_dense(1, 2, &[3.0, 4.0]).unwrap();
    let v = Csr::vstack(&[&a, &b]).unwrap();
    assert_eq!(v.to_dense(), vec![1.0, 0.0, 0.0, 2.0, 3.0, 4.0]);
    let h = Csr::hstack(&[&a, &Csr::identity(2)]).unwrap();
    assert_eq!(h.to_dense(), vec![1.0, 0.0, 1.0, 0.0, 0.0, 2.0, 0.0, 1.0]);
    let s = a.lincomb(2.0, &Csr::identity(2), -1.0).unwrap();
    assert_eq!(s.to_dense(), vec![1.0, 0.0, 0.0, 3.0]);
    assert_eq!(
        v.select_rows(&[2, 0]).unwrap().to_dense(),
        vec![3.0, 4.0, 1.0, 0.0]
    );
}

#[test]
fn bad_shapes_are_typed_errors() {
    let a = Csr::identity(3);
    let b = Csr::zeros(2, 3);
    assert!(matches!(
        a.matmul(&b),
        Err(AutodiffError::ShapeMismatch { .. })
    ));
    assert!(matches!(
        a.mul_vec(&[1.0]),
        Err(AutodiffError::ShapeMismatch { .. })
    ));
    assert!(matches!(
        Csr::vstack(&[&a, &Csr::zeros(1, 2)]),
        Err(AutodiffError::ShapeMismatch { .. })
    ));
    assert!(matches!(
        Csr::hstack(&[&a, &b]),
        Err(AutodiffError::ShapeMismatch { .. })
    ));
    assert!(matches!(
        Csr::from_dense(2, 2, &[1.0]),
        Err(AutodiffError::ShapeMismatch { .. })
    ));
    assert!(matches!(
        Csr::from_triplets(2, 2, &[(2, 0, 1.0)]),
        Err(AutodiffError::IndexOutOfRange { .. })
    ));
    assert!(Csr::new(1, 3, vec![0, 2], vec![2, 1], vec![1.0, 1.0]).is_err());
    assert!(Csr::new(1, 3, vec![0, 1], vec![3], vec![1.0]).is_err());
}
