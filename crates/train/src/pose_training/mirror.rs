//! The left–right mirror map U of the symmetry term E_Y (thesis Sec 5.4.1): reflect across the
//! sagittal plane x = 0 and swap each point with its symmetric counterpart, found as the nearest
//! point to its reflection (exact on a symmetric template).

use rayon::prelude::*;

/// Reflection across the sagittal plane: x ↦ −x (bodykit models face +z with +x to their left).
pub fn reflect(p: [f64; 3]) -> [f64; 3] {
    [-p[0], p[1], p[2]]
}

/// For each point, the index of the point nearest to its reflection (itself on the midline).
pub fn mirror_map(points: &[[f64; 3]]) -> Vec<u32> {
    points
        .par_iter()
        .map(|&p| {
            let q = reflect(p);
            let dist2 = |o: &[f64; 3]| (0..3).map(|c| (o[c] - q[c]).powi(2)).sum::<f64>();
            (0..points.len())
                .min_by(|&a, &b| dist2(&points[a]).total_cmp(&dist2(&points[b])))
                .unwrap_or(0) as u32
        })
        .collect()
}

/// U(X): the mirror image of `points` under `map` (reflect, then swap counterparts).
pub fn mirrored(points: &[[f64; 3]], map: &[u32]) -> Vec<[f64; 3]> {
    map.iter().map(|&m| reflect(points[m as usize])).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pairs_swap_and_midline_stays() {
        let pts = [[0.1, 0.0, 0.0], [0.0, 1.0, 0.0], [-0.1, 0.0, 0.01]];
        let map = mirror_map(&pts);
        assert_eq!(map, vec![2, 1, 0]);
        let u = mirrored(&pts, &map);
        assert_eq!(u[0], [0.1, 0.0, 0.01]);
        assert_eq!(u[1], [-0.0, 1.0, 0.0]);
    }
}
