//! The left–right mirror map U of the symmetry term E_Y (thesis Sec 5.4.1): reflect across the
//! sagittal plane x = 0 and swap each point with its symmetric counterpart, found as the nearest
//! point to its reflection (exact on a symmetric template).

use glam::DVec3;
use rayon::prelude::*;

/// Reflection across the sagittal plane: x ↦ −x (bodykit models face +z with +x to their left).
pub fn reflect(p: DVec3) -> DVec3 {
    DVec3::new(-p.x, p.y, p.z)
}

/// For each point, the index of the point nearest to its reflection (itself on the midline).
pub fn mirror_map(points: &[DVec3]) -> Vec<u32> {
    points
        .par_iter()
        .map(|&p| {
            let q = reflect(p);
            let dist2 = |o: DVec3| o.distance_squared(q);
            (0..points.len())
                .min_by(|&a, &b| dist2(points[a]).total_cmp(&dist2(points[b])))
                .unwrap_or(0) as u32
        })
        .collect()
}

/// U(X): the mirror image of `points` under `map` (reflect, then swap counterparts).
pub fn mirrored(points: &[DVec3], map: &[u32]) -> Vec<DVec3> {
    map.iter().map(|&m| reflect(points[m as usize])).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pairs_swap_and_midline_stays() {
        let pts = [
            DVec3::new(0.1, 0.0, 0.0),
            DVec3::Y,
            DVec3::new(-0.1, 0.0, 0.01),
        ];
        let map = mirror_map(&pts);
        assert_eq!(map, vec![2, 1, 0]);
        let u = mirrored(&pts, &map);
        assert_eq!(u[0], DVec3::new(0.1, 0.0, 0.01));
        assert_eq!(u[1], DVec3::new(-0.0, 1.0, 0.0));
    }
}
