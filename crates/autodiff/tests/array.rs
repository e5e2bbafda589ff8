//! Differentiable arrays: every operation and composed expressions against central
//! finite differences, forward against reverse accumulation, Node plug-in, errors.

use bodykit_autodiff::{
    compare, dogleg, fd_jacobian, Array, ArrayProblem, AutodiffError, Csr, DoglegOptions, Node,
    Scalar,
};

type Build<'a> = dyn Fn(&[Array]) -> Result<Array, AutodiffError> + 'a;

/// Checks `build`'s Jacobian (forward) and a random vjp (reverse) at `x` against
/// finite differences, for variables of the given shapes.
fn check(shapes: &[&[usize]], x: &[f64], build: &Build<'_>) {
    let split = |x: &[f64], live: bool| {
        let mut off = 0;
        shapes
            .iter()
            .map(|s| {
                let n: usize = s.iter().product();
                let v = x[off..off + n].to_vec();
                off += n;
                if live {
                    Array::variable(v, s)
                } else {
                    Array::constant(v, s)
                }
                .unwrap()
            })
            .collect::<Vec<_>>()
    };
    let vars = split(x, true);
    let out = build(&vars).unwrap();
    let wrt: Vec<&Array> = vars.iter().collect();
    let jac = out.jacobian(&wrt).unwrap();
    assert_eq!((jac.nrows, jac.ncols), (out.len(), x.len()));
    let fd = fd_jacobian(
        |x| build(&split(x, false)).unwrap().value().to_vec(),
        x,
        1e-6,
    );
    let d = compare(&jac.to_dense(), &fd);
    assert!(d.max_rel < 1e-6, "forward {d:?}");
    let v: Vec<f64> = (0..out.len())
        .map(|i| ((i * 7 + 3) % 11) as f64 - 5.0)
        .collect();
    let rev = out.vjp(&v, &wrt).unwrap();
    let want = jac.tr_mul_vec(&v).unwrap();
    assert!(compare(&rev, &want).max_rel < 1e-12, "reverse");
}

fn seq(n: usize, scale: f64) -> Vec<f64> {
    (0..n)
        .map(|i| ((i * 37 % 17) as f64 / 17.0 - 0.4) * scale)
        .collect()
}

#[test]
fn elementwise_ops_and_broadcasting() {
    let x: Vec<f64> = seq(6 + 6 + 3 + 1, 2.0).iter().map(|v| v + 0.1).collect();
    check(&[&[2, 3], &[2, 3], &[3], &[]], &x, &|v| {
        let (a, b, row, s) = (&v[0], &v[1], &v[2], &v[3]);
        let pos = b.sq().add(&Array::scalar(1.0))?;
        a.add(b)?
            .mul(&a.sub(row)?)?
            .div(&pos)?
            .add(&row.mul(s)?)?
            .sub(&s.div(&pos)?)?
            .add(&row.sub(a)?)
    });
}

#[test]
fn map_covers_scalar_functions() {
    let x = seq(5, 1.5);
    check(&[&[5]], &x, &|v| {
        let a = &v[0];
        let pos = a.sq().add(&Array::scalar(0.5))?;
        Ok(Array::concat(&[
            &a.map(|t| t.sin() + t.cos() * t.tanh()),
            &pos.map(|t| t.ln() + t.sqrt() + t.powf(1.5)),
            &a.map(|t| t.exp().atan()),
            &a.scale(3.0).neg(),
        ]))
    });
}

#[test]
fn matmul_with_live_dense_and_sparse_operands() {
    let x = seq(6 + 12, 1.0);
    let dense = Array::constant(seq(8, 1.3), &[2, 4]).unwrap();
    let sparse = Csr::from_triplets(3, 2, &[(0, 1, 2.0), (2, 0, -1.0), (2, 1, 0.5)]).unwrap();
    check(&[&[2, 3], &[3, 4]], &x, &|v| {
        let (a, b) = (&v[0], &v[1]);
        let ab = a.matmul(b)?; // live × live (2,4)
        let c = ab.matmul(&dense.transpose()?)?; // live × const (2,2)
        let d = Array::sparse_matmul(&sparse, &c)?; // sparse const × live (3,2)
        let e = a.transpose()?.matmul(&Array::vector(vec![1.0, -2.0]))?; // (3)
        Ok(Array::concat(&[
            &d,
            &e,
            &Array::sparse_matmul(&sparse, &e.take(&[0, 2])?)?,
        ]))
    });
}

#[test]
fn structural_ops() {
    let x = seq(12 + 3, 1.0);
    check(&[&[4, 3], &[3]], &x, &|v| {
        let (p, r) = (&v[0], &v[1]);
        let picked = p.rows(&[3, 0, 3])?; // gather with repeats
        let stacked = Array::vstack(&[&picked, &r.reshape(&[1, 3])?])?;
        let flat = stacked.reshape(&[12])?.take(&[11, 0, 5, 5])?;
        Ok(Array::concat(&[
            &flat,
            &p.sum(),
            &p.mean(),
            &stacked.transpose()?.reshape(&[12])?,
        ]))
    });
}

#[test]
fn rodrigues_alignment_expression() {
    // chumpy-style: s * P.dot(R(r).T) + t − Q.
    let pts = Array::constant(seq(15, 1.0), &[5, 3]).unwrap();
    let target = Array::constant(seq(15, 0.7), &[5, 3]).unwrap();
    let x = [0.3, -0.2, 0.9, 0.1, 0.2, -0.3, 1.1];
    check(&[&[3], &[3], &[]], &x, &|v| {
        let rot = v[0].rodrigues()?;
        pts.matmul(&rot.transpose()?)?
            .mul(&v[2])?
            .add(&v[1])?
            .sub(&target)
    });
    // At r = 0 too (small-angle branch).
    check(&[&[3]], &[0.0, 0.0, 0.0], &|v| v[0].rodrigues());
}

#[test]
fn dyn_map_and_node_plug_in() {
    /// y = (x0·x1, sin x2) with a hand-written Jacobian.
    struct Custom;
    impl Node for Custom {
        fn input_len(&self) -> usize {
            3
        }
        fn output_len(&self) -> usize {
            2
        }
        fn eval(&self, x: &[f64], j: bool) -> Result<(Vec<f64>, Option<Csr>), AutodiffError> {
            let y = vec![x[0] * x[1], x[2].sin()];
            let jac = Csr::from_triplets(2, 3, &[(0, 0, x[1]), (0, 1, x[0]), (1, 2, x[2].cos())])?;
            Ok((y, j.then_some(jac)))
        }
    }
    let x = [0.4, -1.2, 0.7];
    check(&[&[3]], &x, &|v| {
        let y = v[0].apply(&Custom)?;
        let z = v[0].map_dyn(|a| vec![a[0].atan2(a[1]) * a[2], (a[0] * a[1]).exp()])?;
        Ok(Array::concat(&[&y, &z, &y.mul(&z)?]))
    });
}

#[test]
fn reverse_gradient_of_a_wide_scalar_objective() {
    // Σ (w_i − c_i)² · k over 50 000 parameters: gradient by reverse accumulation.
    let n = 50_000;
    let c: Vec<f64> = (0..n).map(|i| (i % 13) as f64).collect();
    let w = Array::variable(vec![1.0; n], &[n]).unwrap();
    let obj = w
        .sub(&Array::vector(c.clone()))
        .unwrap()
        .sq()
        .sum()
        .scale(0.5);
    let g = obj.gradient(&[&w]).unwrap();
    assert_eq!(g.len(), n);
    for i in [0, 1, 12, 49_999] {
        assert!((g[i] - (1.0 - c[i]) * 0.5 * 2.0).abs() < 1e-12);
    }
}

#[test]
fn array_problem_solves_chumpy_style() {
    let truth = [0.2, -0.5, 0.3, 0.1, -0.2, 0.4, 1.3];
    let src: Vec<[f64; 3]> = (0..30)
        .map(|i| {
            let v = seq(3, 1.0 + i as f64 * 0.1);
            [
                v[0] + i as f64 * 0.01,
                v[1] - i as f64 * 0.02,
                v[2] * (i % 3) as f64,
            ]
        })
        .collect();
    let rot = bodykit_autodiff::rotation::rodrigues(&[truth[0], truth[1], truth[2]]);
    let dst: Vec<[f64; 3]> = src
        .iter()
        .map(|p| {
            let q = bodykit_autodiff::rotation::mat3_vec(&rot, p);
            [
                truth[6] * q[0] + truth[3],
                truth[6] * q[1] + truth[4],
                truth[6] * q[2] + truth[5],
            ]
        })
        .collect();
    let (p, q) = (Array::points(&src), Array::points(&dst));
    let problem = ArrayProblem::new(
        vec![vec![3], vec![3], vec![]],
        |v: &[Array]| {
            p.matmul(&v[0].rodrigues()?.transpose()?)?
                .mul(&v[2])?
                .add(&v[1])?
                .sub(&q)
        },
        &[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
    )
    .unwrap();
    let r = dogleg(
        &problem,
        &[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
        &DoglegOptions::default(),
    )
    .unwrap();
    for (got, want) in r.x.iter().zip(truth) {
        assert!((got - want).abs() < 1e-8, "{r:?}");
    }
    assert!(r.final_cost < 1e-20);
}

#[test]
fn array_bad_input_is_typed() {
    let a = Array::variable(vec![1.0; 6], &[2, 3]).unwrap();
    let b = Array::constant(vec![1.0; 4], &[2, 2]).unwrap();
    assert!(matches!(
        Array::constant(vec![1.0; 5], &[2, 3]),
        Err(AutodiffError::ShapeMismatch { .. })
    ));
    assert!(matches!(
        a.add(&b),
        Err(AutodiffError::ShapeMismatch { .. })
    ));
    assert!(matches!(
        a.matmul(&b),
        Err(AutodiffError::ShapeMismatch { .. })
    ));
    assert!(matches!(
        a.reshape(&[5]),
        Err(AutodiffError::ShapeMismatch { .. })
    ));
    assert!(matches!(
        a.take(&[6]),
        Err(AutodiffError::IndexOutOfRange { .. })
    ));
    assert!(matches!(
        a.rows(&[2]),
        Err(AutodiffError::IndexOutOfRange { .. })
    ));
    assert!(matches!(
        a.rodrigues(),
        Err(AutodiffError::ShapeMismatch { .. })
    ));
    assert!(matches!(
        a.jacobian(&[&b]),
        Err(AutodiffError::Invalid { .. })
    ));
    assert!(matches!(
        a.jacobian(&[&a, &a]),
        Err(AutodiffError::Invalid { .. })
    ));
    assert!(matches!(
        a.gradient(&[&a]),
        Err(AutodiffError::ShapeMismatch { .. })
    ));
    // Unrelated variables get zero columns; constants have empty Jacobians.
    let other = Array::variable(vec![0.0; 2], &[2]).unwrap();
    let j = a.sum().jacobian(&[&other, &a]).unwrap();
    assert_eq!(j.to_dense(), vec![0.0, 0.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]);
    assert_eq!(b.jacobian(&[&a]).unwrap().nnz(), 0);
}

#[test]
fn wide_variables_use_the_sparse_forward_path() {
    // 40 + 3 columns (> 32): forward accumulation keeps CSR Jacobians throughout.
    let x = seq(40 + 3, 1.0);
    let m = Csr::from_triplets(
        5,
        10,
        &[(0, 9, 1.0), (1, 0, -2.0), (4, 4, 0.5), (4, 5, 1.5)],
    )
    .unwrap();
    check(&[&[10, 4], &[3]], &x, &|v| {
        let (a, r) = (&v[0], &v[1]);
        let rows = a
            .rows(&[1, 7, 7])?
            .matmul(&Array::constant(seq(12, 0.5), &[4, 3])?)?;
        let mixed = rows
            .mul(r)?
            .add(&r.rodrigues()?.reshape(&[9])?.take(&[0, 4, 8])?)?;
        let y = Array::sparse_matmul(&m, a)?.map(|t| t.sin());
        Ok(Array::concat(&[
            &mixed,
            &y,
            &a.sum(),
            &a.transpose()?.reshape(&[40])?.sq(),
        ]))
    });
}

#[test]
fn shared_subexpressions_keep_their_jacobians() {
    // u is read by an identity, a diagonal, a product with itself and the output, so
    // reusing a Jacobian's storage must wait for its last reader; 4 columns take the
    // dense forward path, 40 the sparse one.
    for n in [4, 40] {
        let x = seq(n, 1.0);
        check(&[&[n]], &x, &|v| {
            let u = v[0].map(|t| t.sin());
            let w = u.reshape(&[n])?.add(&u.scale(2.0))?;
            Ok(Array::concat(&[&w, &u.mul(&u)?, &u, &w.sq()]))
        });
    }
}
