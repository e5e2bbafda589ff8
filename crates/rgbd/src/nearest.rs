//! Nearest-vertex queries on a uniform hash grid (the point-to-surface depth term asks one per
//! depth point per evaluation; brute force over ten thousand vertices dominated the fit).

use std::collections::HashMap;

use glam::{DVec3, I64Vec3};

/// Grid cell size (metres): about the spacing of depth points on the body at fitting scales.
const CELL: f64 = 0.05;
/// Shells searched before falling back to brute force (queries far from every candidate).
const MAX_SHELLS: i64 = 4;

/// Candidate points bucketed by grid cell.
pub struct Grid<'a> {
    points: &'a [DVec3],
    cells: HashMap<I64Vec3, Vec<usize>>,
    all: Vec<usize>,
}

fn cell(p: DVec3) -> I64Vec3 {
    (p / CELL).floor().as_i64vec3()
}

impl<'a> Grid<'a> {
    /// A grid over `points[i]` for the indices `candidates`.
    pub fn new(points: &'a [DVec3], candidates: impl IntoIterator<Item = usize>) -> Self {
        let all: Vec<usize> = candidates.into_iter().collect();
        let mut cells: HashMap<I64Vec3, Vec<usize>> = HashMap::new();
        for &i in &all {
            cells.entry(cell(points[i])).or_default().push(i);
        }
        Grid { points, cells, all }
    }

    /// Index of the candidate nearest to `q` (exact): searched in growing shells of cells
    /// around `q`'s, by brute force beyond `MAX_SHELLS`; `None` without candidates.
    pub fn nearest(&self, q: DVec3) -> Option<usize> {
        if self.cells.is_empty() {
            return None;
        }
        let c = cell(q);
        let d2 = |i: usize| q.distance_squared(self.points[i]);
        let mut best: Option<(f64, usize)> = None;
        for radius in 1..=MAX_SHELLS {
            for dx in -radius..=radius {
                for dy in -radius..=radius {
                    for dz in -radius..=radius {
                        if dx.abs().max(dy.abs()).max(dz.abs()) < radius && radius > 1 {
                            continue;
                        }
                        let key = c + I64Vec3::new(dx, dy, dz);
                        for &i in self.cells.get(&key).into_iter().flatten() {
                            let d = d2(i);
                            if best.is_none_or(|(b, _)| d < b) {
                                best = Some((d, i));
                            }
                        }
                    }
                }
            }
            // everything within `radius` cells is searched: a hit closer than that is exact
            if let Some((d, i)) = best {
                if d.sqrt() <= radius as f64 * CELL {
                    return Some(i);
                }
            }
        }
        self.all
            .iter()
            .copied()
            .min_by(|&a, &b| d2(a).total_cmp(&d2(b)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_brute_force() {
        let pts: Vec<DVec3> = (0..500)
            .map(|i| {
                let t = i as f64 * 0.37;
                DVec3::new(t.sin() * 0.4, (t * 1.3).cos() * 0.8, (t * 0.7).sin() * 0.2)
            })
            .collect();
        let grid = Grid::new(&pts, (0..pts.len()).filter(|i| i % 3 != 0));
        for k in 0..200 {
            let s = k as f64 * 0.11;
            // some queries far outside the points (the brute-force fallback)
            let far = if k % 7 == 0 { 3.0 } else { 1.0 };
            let q = DVec3::new(s.cos() * 0.6 * far, s.sin() * 1.1, (s * 2.0).cos() * 0.5);
            // An independent distance: summed squared coordinate differences.
            let brute = (0..pts.len())
                .filter(|i| i % 3 != 0)
                .min_by(|&a, &b| {
                    let d = |i: usize| (0..3).map(|c| (q[c] - pts[i][c]).powi(2)).sum::<f64>();
                    d(a).total_cmp(&d(b))
                })
                .unwrap();
            assert_eq!(grid.nearest(q), Some(brute));
        }
    }
}
