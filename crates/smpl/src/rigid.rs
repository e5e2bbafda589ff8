//! Rigid alignment of corresponding point sets: centroids and the Kabsch rotation, for moving a
//! trained subject onto a reference and for a first root pose from markers.

use faer::Mat;
use glam::{DMat3, DVec3};

/// Mean of `points` (the origin when there are none).
pub fn centroid(points: &[DVec3]) -> DVec3 {
    points.iter().sum::<DVec3>() / points.len().max(1) as f64
}

/// The rotation R minimising Σ ‖R(a − ā) − (b − b̄)‖² over corresponding points (Kabsch), a
/// proper rotation even for reflected sets; the identity when the SVD fails.
pub fn procrustes(a: &[DVec3], b: &[DVec3]) -> DMat3 {
    let (ma, mb) = (centroid(a), centroid(b));
    let h = Mat::from_fn(3, 3, |r, c| {
        a.iter()
            .zip(b)
            .map(|(p, q)| (p[r] - ma[r]) * (q[c] - mb[c]))
            .sum::<f64>()
    });
    let Ok(svd) = h.thin_svd() else {
        return DMat3::IDENTITY;
    };
    let (u, v) = (svd.U(), svd.V());
    // R = V diag(1, 1, d) Uᵀ with d = det(V Uᵀ), so R is a proper rotation.
    let v_d_ut = |d: [f64; 3]| {
        let entry = |r: usize, c: usize| (0..3).map(|i| v[(r, i)] * d[i] * u[(c, i)]).sum();
        DMat3::from_cols_array_2d(&core::array::from_fn(|c| {
            core::array::from_fn(|r| entry(r, c))
        }))
    };
    let det = v_d_ut([1.0; 3]).determinant();
    v_d_ut([1.0, 1.0, det.signum()])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::rodrigues;

    #[test]
    fn procrustes_recovers_a_rotation_and_not_a_reflection() {
        let a: Vec<DVec3> = (0..20)
            .map(|i| {
                let t = i as f64;
                DVec3::new(t.sin(), (1.3 * t).cos(), 0.1 * t)
            })
            .collect();
        let r = rodrigues(DVec3::new(0.2, 0.7, -0.3));
        let shift = DVec3::new(1.0, 0.0, -2.0);
        let b: Vec<DVec3> = a.iter().map(|&p| r * p + shift).collect();
        assert!(procrustes(&a, &b).abs_diff_eq(r, 1e-9));
        // Mirrored targets: still a rotation (det +1), never the reflection.
        let mirrored: Vec<DVec3> = b.iter().map(|p| DVec3::new(-p.x, p.y, p.z)).collect();
        assert!((procrustes(&a, &mirrored).determinant() - 1.0).abs() < 1e-9);
        assert_eq!(centroid(&[]), DVec3::ZERO);
    }
}
