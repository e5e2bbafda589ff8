//! NNLS against brute-force enumeration of active sets; PCA against an explicit SVD of the bodies.

use bodykit_autodiff::random::SplitMix64;
use bodykit_train::nnls;
use bodykit_train::pca::{Pca, TargetSpan};
use bodykit_train::shape_family::ShapeFamily;
use faer::Mat;

fn random(rng: &mut SplitMix64, rows: usize, cols: usize) -> Mat<f64> {
    Mat::from_fn(rows, cols, |_, _| 2.0 * rng.uniform() - 1.0)
}

/// min ‖Ax − b‖² over x ≥ 0 by trying every support set (exact for small n).
fn brute_force(a: &Mat<f64>, b: &Mat<f64>) -> (Vec<f64>, f64) {
    let n = a.ncols();
    let cost = |x: &[f64]| {
        let xm = Mat::from_fn(n, 1, |i, _| x[i]);
        (a * &xm - b).squared_norm_l2()
    };
    let mut best = (vec![0.0; n], cost(&vec![0.0; n]));
    for mask in 1u32..(1 << n) {
        let set: Vec<usize> = (0..n).filter(|i| mask & (1 << i) != 0).collect();
        let sub = Mat::from_fn(a.nrows(), set.len(), |r, c| a[(r, set[c])]);
        let z = sub.thin_svd().unwrap().pseudoinverse() * b;
        if (0..set.len()).all(|i| z[(i, 0)] >= 0.0) {
            let mut x = vec![0.0; n];
            set.iter().enumerate().for_each(|(i, &j)| x[j] = z[(i, 0)]);
            let c = cost(&x);
            if c < best.1 {
                best = (x, c);
            }
        }
    }
    best
}

#[test]
fn nnls_matches_brute_force() {
    let mut rng = SplitMix64::new(7);
    for trial in 0..40 {
        let (m, n) = (12, 7);
        let a = random(&mut rng, m, n);
        let b = random(&mut rng, m, 1);
        let g = a.transpose() * &a;
        let h: Vec<f64> = (a.transpose() * &b).col(0).iter().copied().collect();
        let x = nnls::solve(&g, &h).unwrap();
        let (xr, cr) = brute_force(&a, &b);
        assert!(x.iter().all(|&v| v >= 0.0));
        let xm = Mat::from_fn(n, 1, |i, _| x[i]);
        let c = (&a * &xm - &b).squared_norm_l2();
        assert!(
            (c - cr).abs() <= 1e-9 * (1.0 + cr),
            "trial {trial}: cost {c} vs brute force {cr}"
        );
        for (p, q) in x.iter().zip(&xr) {
            assert!((p - q).abs() < 1e-6, "trial {trial}: {x:?} vs {xr:?}");
        }
    }
}

#[test]
fn nnls_recovers_a_sparse_nonnegative_solution() {
    let mut rng = SplitMix64::new(11);
    let a = random(&mut rng, 60, 30);
    let truth: Vec<f64> = (0..30)
        .map(|i| {
            if i % 7 == 0 {
                1.0 + i as f64 / 10.0
            } else {
                0.0
            }
        })
        .collect();
    let b = &a * Mat::from_fn(30, 1, |i, _| truth[i]);
    let x = nnls::solve(
        &(a.transpose() * &a),
        &(a.transpose() * &b)
            .col(0)
            .iter()
            .copied()
            .collect::<Vec<_>>(),
    )
    .unwrap();
    for (p, q) in x.iter().zip(&truth) {
        assert!((p - q).abs() < 1e-8, "{x:?}");
    }
}

/// A synthetic family: `t` random targets on `n` vertices.
fn family(rng: &mut SplitMix64, t: usize, n: usize) -> ShapeFamily {
    ShapeFamily {
        num_vertices: n,
        base: (0..3 * n).map(|_| rng.uniform()).collect(),
        base_joints: vec![0.0; 72],
        targets: random(rng, t, 3 * n),
        target_joints: Mat::zeros(t, 72),
        factors: vec![vec![]; t],
        names: vec![String::new(); t],
    }
}

#[test]
fn pca_matches_explicit_svd() {
    let mut rng = SplitMix64::new(3);
    let fam = family(&mut rng, 6, 25);
    let span = TargetSpan::new(&fam);
    let (s, k) = (40, 4);
    // Unequal spread per target so the variances are distinct.
    let w = Mat::from_fn(s, 6, |_, t| (rng.uniform() - 0.5) * (1.0 + t as f64));
    let pca = Pca::fit(&fam, &span, &w, k).unwrap();
    let x = fam.vertices(&w);
    let mean: Vec<f64> = (0..x.ncols())
        .map(|c| (0..s).map(|r| x[(r, c)]).sum::<f64>() / s as f64)
        .collect();
    for (a, b) in pca.mean.iter().zip(&mean) {
        assert!((a - b).abs() < 1e-12);
    }
    let xc = Mat::from_fn(s, x.ncols(), |r, c| x[(r, c)] - mean[c]);
    let svd = xc.thin_svd().unwrap();
    for i in 0..k {
        let var = svd.S().column_vector()[i].powi(2) / (s - 1) as f64;
        assert!((pca.variances[i] - var).abs() < 1e-9 * var, "variance {i}");
        let dot: f64 = (0..x.ncols())
            .map(|r| pca.components[(r, i)] * svd.V()[(r, i)])
            .sum();
        assert!(
            (dot.abs() - 1.0).abs() < 1e-8,
            "component {i}: |cos| = {}",
            dot.abs()
        );
    }
    // β = Sᵀ(x − T̄)/‖S_k‖² has unit variance per component over the training set.
    let sd = pca.shapedirs();
    for b in 0..k {
        let col: Vec<f64> = (0..x.ncols()).map(|r| sd[r * k + b]).collect();
        let n2: f64 = col.iter().map(|v| v * v).sum();
        let betas: Vec<f64> = (0..s)
            .map(|r| (0..x.ncols()).map(|c| xc[(r, c)] * col[c]).sum::<f64>() / n2)
            .collect();
        let var = betas.iter().map(|b| b * b).sum::<f64>() / (s - 1) as f64;
        assert!((var - 1.0).abs() < 1e-9, "β_{b} variance {var}");
    }
    // Held-out errors against explicit projection onto the first k directions.
    let wh = Mat::from_fn(5, 6, |_, _| rng.uniform() - 0.5);
    let xh = fam.vertices(&wh);
    let rows = pca.held_out_errors(&wh);
    for (kk, row) in rows.iter().enumerate() {
        let mut sum = 0.0;
        for h in 0..5 {
            let mut r: Vec<f64> = (0..x.ncols()).map(|c| xh[(h, c)] - mean[c]).collect();
            for i in 0..kk {
                let a: f64 = (0..x.ncols()).map(|c| r[c] * pca.components[(c, i)]).sum();
                (0..x.ncols()).for_each(|c| r[c] -= a * pca.components[(c, i)]);
            }
            sum += r
                .chunks(3)
                .map(|p| (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt())
                .sum::<f64>();
        }
        assert!((row.mean - sum / (5.0 * 25.0)).abs() < 1e-10, "k = {kk}");
    }
    assert!(rows
        .windows(2)
        .all(|p| p[1].explained >= p[0].explained - 1e-12));
}

#[test]
fn pca_refuses_fewer_samples_than_components() {
    let mut rng = SplitMix64::new(5);
    let fam = family(&mut rng, 6, 10);
    let span = TargetSpan::new(&fam);
    let w = random(&mut rng, 4, 6);
    let err = Pca::fit(&fam, &span, &w, 4).err().unwrap().to_string();
    assert!(err.contains("samples"), "{err}");
}
