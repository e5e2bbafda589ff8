//! Non-negative least squares, min ‖Ax − b‖² subject to x ≥ 0, by the Lawson–Hanson active-set
//! method (Lawson & Hanson 1974, ch. 23) on the normal equations G = AᵀA, h = Aᵀb.

use crate::error::{Result, TrainError};
use faer::linalg::solvers::Solve;
use faer::{Mat, Side};

/// Solves the NNLS problem given `g` = AᵀA (n × n) and `h` = Aᵀb; the solution is sparse: only the
/// variables in the final passive set are non-zero.
pub fn solve(g: &Mat<f64>, h: &[f64]) -> Result<Vec<f64>> {
    let n = h.len();
    assert_eq!((g.nrows(), g.ncols()), (n, n), "nnls: G must be n × n");
    let scale = h
        .iter()
        .fold(0.0f64, |m, x| m.max(x.abs()))
        .max(f64::MIN_POSITIVE);
    let tol = 1e-12 * scale;
    let ridge = 1e-12 * (0..n).map(|i| g[(i, i)]).fold(0.0, f64::max);
    let mut x = vec![0.0; n];
    let mut passive = vec![false; n];
    for _ in 0..3 * n.max(1) {
        // Dual variables (negative gradient); optimal when none of the active ones is positive.
        let grad: Vec<f64> = (0..n)
            .map(|i| {
                h[i] - (0..n)
                    .filter(|&j| x[j] != 0.0)
                    .map(|j| g[(i, j)] * x[j])
                    .sum::<f64>()
            })
            .collect();
        let Some(j) = (0..n)
            .filter(|&i| !passive[i] && grad[i] > tol)
            .max_by(|&a, &b| grad[a].total_cmp(&grad[b]))
        else {
            return Ok(x);
        };
        passive[j] = true;
        loop {
            let set: Vec<usize> = (0..n).filter(|&i| passive[i]).collect();
            let z = solve_subset(g, h, &set, ridge)?;
            if z.iter().all(|&zi| zi > 0.0) {
                x.iter_mut().for_each(|xi| *xi = 0.0);
                set.iter().zip(&z).for_each(|(&i, &zi)| x[i] = zi);
                break;
            }
            // Step from x towards z until the first passive variable hits zero, then drop it (and any
            // other that reached zero).
            let (alpha, first) = set
                .iter()
                .zip(&z)
                .filter(|(_, &zi)| zi <= 0.0)
                .map(|(&i, &zi)| (x[i] / (x[i] - zi), i))
                .fold(
                    (f64::INFINITY, usize::MAX),
                    |a, b| if b.0 < a.0 { b } else { a },
                );
            for (&i, &zi) in set.iter().zip(&z) {
                x[i] += alpha * (zi - x[i]);
                if i == first || x[i] <= 0.0 {
                    x[i] = 0.0;
                    passive[i] = false;
                }
            }
            if set.iter().all(|&i| !passive[i]) {
                break;
            }
        }
    }
    Err(TrainError::Numerical {
        stage: "NNLS",
        what: format!("no convergence in {} iterations", 3 * n),
    })
}

/// Unconstrained least squares restricted to the variables `set`: G_SS z = h_S (Cholesky, tiny ridge).
fn solve_subset(g: &Mat<f64>, h: &[f64], set: &[usize], ridge: f64) -> Result<Vec<f64>> {
    let m = set.len();
    let gs = Mat::from_fn(m, m, |a, b| {
        g[(set[a], set[b])] + if a == b { ridge } else { 0.0 }
    });
    let hs = Mat::from_fn(m, 1, |a, _| h[set[a]]);
    let llt = gs.llt(Side::Lower).map_err(|e| TrainError::Numerical {
        stage: "NNLS",
        what: format!("subproblem not positive definite: {e:?}"),
    })?;
    let z = llt.solve(&hs);
    Ok((0..m).map(|a| z[(a, 0)]).collect())
}
