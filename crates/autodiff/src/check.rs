//! Central finite-difference Jacobians and their comparison with analytic ones.

/// Dense central-difference Jacobian of `f` at `x` (row-major, `f(x).len()` rows ×
/// `x.len()` columns): column j is (f(x + h eⱼ) − f(x − h eⱼ)) / 2h with
/// h = eps·max(1, |xⱼ|).
pub fn fd_jacobian<F: Fn(&[f64]) -> Vec<f64>>(f: F, x: &[f64], eps: f64) -> Vec<f64> {
    let n = x.len();
    let m = f(x).len();
    let mut jac = vec![0.0; m * n];
    let mut xp = x.to_vec();
    for j in 0..n {
        let h = eps * x[j].abs().max(1.0);
        xp[j] = x[j] + h;
        let fp = f(&xp);
        xp[j] = x[j] - h;
        let fm = f(&xp);
        xp[j] = x[j];
        for i in 0..m.min(fp.len()).min(fm.len()) {
            jac[i * n + j] = (fp[i] - fm[i]) / (2.0 * h);
        }
    }
    jac
}

/// Largest differences between two Jacobians of equal layout.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JacobianDiff {
    /// max |a − b| over all entries.
    pub max_abs: f64,
    /// max |a − b| / max(|a|, |b|, 1) over all entries (relative for large entries,
    /// absolute for small ones, so zeros do not blow it up).
    pub max_rel: f64,
}

/// Compares an analytic Jacobian with a finite-difference one, entry by entry.
/// A length mismatch or any NaN yields infinite errors, so a comparison never
/// passes by accident.
pub fn compare(analytic: &[f64], fd: &[f64]) -> JacobianDiff {
    if analytic.len() != fd.len() {
        return JacobianDiff {
            max_abs: f64::INFINITY,
            max_rel: f64::INFINITY,
        };
    }
    let mut d = JacobianDiff {
        max_abs: 0.0,
        max_rel: 0.0,
    };
    for (&a, &b) in analytic.iter().zip(fd) {
        let e = (a - b).abs();
        let e = if e.is_nan() { f64::INFINITY } else { e };
        d.max_abs = d.max_abs.max(e);
        d.max_rel = d.max_rel.max(e / a.abs().max(b.abs()).max(1.0));
    }
    d
}

/// Checks `f`'s analytic Jacobian `jac` (dense row-major) against central differences
/// at `x`; returns the differences.
pub fn check<F: Fn(&[f64]) -> Vec<f64>>(f: F, jac: &[f64], x: &[f64], eps: f64) -> JacobianDiff {
    compare(jac, &fd_jacobian(f, x, eps))
}
