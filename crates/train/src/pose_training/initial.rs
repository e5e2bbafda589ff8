//! The starting point of pose training (thesis Sec 5.4.1, Fig 5-7): a part segmentation (each vertex
//! to the joint with its largest template blend weight), the initial weights 𝒲_I diffused from it over
//! the mesh edges, and the initial regressor 𝒥_I averaging the ring of vertices where two parts meet.

use bodykit_smpl::Model;
use glam::DVec3;

/// The undirected edges of the mesh faces, each once, `a < b`.
pub fn edges(model: &Model) -> Vec<[u32; 2]> {
    let mut e: Vec<[u32; 2]> = model
        .faces
        .iter()
        .flat_map(|f| [[f[0], f[1]], [f[1], f[2]], [f[2], f[0]]])
        .filter(|[a, b]| a != b)
        .map(|[a, b]| [a.min(b), a.max(b)])
        .collect();
    e.sort_unstable();
    e.dedup();
    e
}

/// Part of each vertex: the joint with its largest blend weight in `model`.
pub fn segmentation(model: &Model) -> Vec<usize> {
    let k = model.num_joints();
    model
        .weights
        .chunks_exact(k)
        .map(|row| {
            (0..k)
                .max_by(|&a, &b| row[a].total_cmp(&row[b]))
                .unwrap_or(0)
        })
        .collect()
}

/// Rounds of neighbour averaging that spread weights over about `length` (m) of `vertices`' mesh:
/// (length / mean edge length)², at least one.
pub fn diffusion_steps(vertices: &[DVec3], edges: &[[u32; 2]], length: f64) -> usize {
    let total: f64 = edges
        .iter()
        .map(|&[a, b]| vertices[a as usize].distance(vertices[b as usize]))
        .sum();
    let mean = total / edges.len().max(1) as f64;
    if mean > 0.0 {
        ((length / mean).powi(2).round() as usize).max(1)
    } else {
        1
    }
}

/// Initial weights: the one-hot segmentation smoothed by `steps` rounds of averaging each vertex with
/// its edge neighbours, dense (N, K) row-major, rows summing to 1.
pub fn diffused_weights(parts: &[usize], k: usize, edges: &[[u32; 2]], steps: usize) -> Vec<f64> {
    let n = parts.len();
    let mut w = vec![0.0; n * k];
    parts
        .iter()
        .enumerate()
        .for_each(|(v, &p)| w[v * k + p] = 1.0);
    let mut degree = vec![1.0; n];
    for &[a, b] in edges {
        degree[a as usize] += 1.0;
        degree[b as usize] += 1.0;
    }
    for _ in 0..steps {
        let mut next = w.clone();
        for &[a, b] in edges {
            let (a, b) = (a as usize, b as usize);
            for j in 0..k {
                next[a * k + j] += w[b * k + j];
                next[b * k + j] += w[a * k + j];
            }
        }
        for (row, d) in next.chunks_exact_mut(k).zip(&degree) {
            row.iter_mut().for_each(|x| *x /= d);
        }
        w = next;
    }
    w
}

/// The `m` largest entries of each row of a dense (N, K) weight matrix, renormalised to sum to 1.
pub fn truncate(weights: &[f64], k: usize, m: usize) -> Vec<f64> {
    let mut out = vec![0.0; weights.len()];
    for (row, dst) in weights.chunks_exact(k).zip(out.chunks_exact_mut(k)) {
        let mut order: Vec<usize> = (0..k).collect();
        order.sort_by(|&a, &b| row[b].total_cmp(&row[a]));
        let sum: f64 = order[..m.min(k)].iter().map(|&j| row[j]).sum();
        for &j in &order[..m.min(k)] {
            dst[j] = row[j] / sum;
        }
    }
    out
}

/// 𝒥_I: joint k is the mean of the vertices of parts k and parent(k) that share an edge with the
/// other part; the root pools its rings with all its children. A joint without such a ring keeps
/// `model`'s regressor row.
pub fn ring_regressor(model: &Model, parts: &[usize], edges: &[[u32; 2]]) -> Vec<Vec<(u32, f64)>> {
    let k = model.num_joints();
    let mut rings: Vec<Vec<u32>> = vec![Vec::new(); k];
    for &[a, b] in edges {
        let (pa, pb) = (parts[a as usize], parts[b as usize]);
        if pa == pb {
            continue;
        }
        // The joint between a child part and its parent part.
        let joint = if model.parents[pa] == Some(pb) {
            Some(pa)
        } else if model.parents[pb] == Some(pa) {
            Some(pb)
        } else {
            None
        };
        if let Some(j) = joint {
            rings[j].extend([a, b]);
            if model.parents[j] == Some(0) {
                rings[0].extend([a, b]);
            }
        }
    }
    rings
        .into_iter()
        .enumerate()
        .map(|(j, mut ring)| {
            ring.sort_unstable();
            ring.dedup();
            if ring.is_empty() {
                return model.j_regressor[j].clone();
            }
            let w = 1.0 / ring.len() as f64;
            ring.into_iter().map(|v| (v, w)).collect()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn diffusion_keeps_rows_normalised_and_spreads_across_the_boundary() {
        // A path 0-1-2-3 split into parts 0 | 1.
        let parts = [0, 0, 1, 1];
        let edges = [[0, 1], [1, 2], [2, 3]];
        let w = diffused_weights(&parts, 2, &edges, 3);
        for row in w.chunks_exact(2) {
            assert!((row[0] + row[1] - 1.0).abs() < 1e-12);
        }
        assert!(w[2 + 1] > 0.0 && w[2 + 1] < 0.5, "vertex 1 gains part 1");
        assert!(w[0] > w[2], "vertex 0 stays more part 0 than vertex 1");
        let t = truncate(&[0.5, 0.3, 0.2], 3, 2);
        // Unit edges: 2 m of diffusion is 4 rounds; a short length still diffuses once.
        let line = [0.0, 1.0, 2.0, 3.0].map(|x| DVec3::new(x, 0.0, 0.0));
        assert_eq!(diffusion_steps(&line, &edges, 2.0), 4);
        assert_eq!(diffusion_steps(&line, &edges, 0.1), 1);
        assert!((t[0] - 0.625).abs() < 1e-12 && t[2] == 0.0);
    }

    #[test]
    fn ring_regressor_averages_the_part_boundary() {
        let model = bodykit_smpl::builtin::load("default").unwrap().unwrap();
        let parts = segmentation(&model);
        let reg = ring_regressor(&model, &parts, &edges(&model));
        let joints = bodykit_smpl::Model {
            j_regressor: reg,
            ..model.clone()
        }
        .regress_joints(&model.v_template);
        let truth = model.regress_joints(&model.v_template);
        for (j, (a, b)) in joints.iter().zip(&truth).enumerate() {
            let d = a.distance(*b);
            // Only a starting point: the collar rings (to spine3) sit up to 8 cm off.
            assert!(d < 0.1, "joint {j} is {d} m from the model's");
        }
    }
}
