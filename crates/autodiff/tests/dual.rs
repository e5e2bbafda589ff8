//! Jets and DynJets against central finite differences, for every Scalar function.

use bodykit_autodiff::{compare, fd_jacobian, jet_jacobian, DynJet, Jet, Scalar};
use proptest::prelude::*;

/// A composite of every elementary function, generic over Scalar.
fn all_ops<S: Scalar>(x: &[S]) -> Vec<S> {
    let (a, b, c) = (x[0], x[1], x[2]);
    let pos = a * a + 1.5; // > 0 for ln, sqrt, powf
    let unit = b.tanh() * 0.9; // in (−1, 1) for asin/acos
    vec![
        a + b * c - a / (c * c + 2.0),
        a.sin() * b.cos() + c.tan() * 0.1,
        unit.asin() + unit.acos() * 2.0 + b.atan(),
        b.atan2(pos),
        (a * 0.3).exp() + pos.ln() + pos.sqrt(),
        pos.powi(3) + pos.powf(1.7) + pos.pow(b * 0.5),
        (a - b).abs() + (c * 0.5).tanh(),
        -a + 2.0 - b * 3.0 / pos + S::one() / pos,
        pos.sq() - (a - 1.0) * (b + 1.0),
    ]
}

proptest! {
    #[test]
    fn jet_matches_finite_differences(a in -2.0f64..2.0, b in -2.0f64..2.0, c in -1.0f64..1.0) {
        prop_assume!((a - b).abs() > 1e-3);
        let x = [a, b, c];
        let (vals, jac) = jet_jacobian(|v: &[Jet<3>; 3]| all_ops(v), x);
        let fd = fd_jacobian(all_ops, &x, 1e-6);
        prop_assert_eq!(vals, all_ops(&x));
        let d = compare(&jac, &fd);
        prop_assert!(d.max_rel < 1e-6, "{:?}", d);
    }

    #[test]
    fn dynjet_equals_jet(a in -2.0f64..2.0, b in -2.0f64..2.0, c in -1.0f64..1.0) {
        let x = [a, b, c];
        let (v1, j1) = jet_jacobian(|v: &[Jet<3>; 3]| all_ops(v), x);
        let (v2, j2) = DynJet::jacobian(&x, all_ops);
        prop_assert_eq!(v1, v2);
        prop_assert!(compare(&j1, &j2).max_abs < 1e-12);
    }
}

#[test]
fn nested_dynjet_scopes_do_not_interfere() {
    let outer = DynJet::scope(&[2.0, 3.0], |v| {
        let p = v[0] * v[1];
        let (_, inner) = DynJet::jacobian(&[5.0], |w| vec![w[0] * w[0]]);
        assert_eq!(inner, vec![10.0]);
        (p * v[0]).gradient()
    });
    assert_eq!(outer, vec![12.0, 4.0]);
}

#[test]
fn jet_variable_out_of_range_is_constant() {
    let j = Jet::<2>::variable(1.0, 5);
    assert_eq!(j.d, [0.0, 0.0]);
    assert_eq!(Jet::<2>::from_f64(4.0).sqrt().value(), 2.0);
}

#[test]
fn constants_on_the_left() {
    let x = Jet::<1>::variable(2.0, 0);
    let y = 1.0 / x + 3.0 - x + 2.0 * x - (1.0 - x);
    assert_eq!(y.v, 1.0 / 2.0 + 3.0 - 2.0 + 4.0 + 1.0);
    assert_eq!(y.d[0], -0.25 - 1.0 + 2.0 + 1.0);
}
