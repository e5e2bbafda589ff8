//! Small closed test and benchmark meshes around the origin, faces wound counter-clockwise seen from
//! outside (outward normals).

use std::collections::HashMap;

use glam::DVec3;

/// Vertices and triangles of a mesh.
#[derive(Clone, Debug, PartialEq)]
pub struct Mesh {
    /// Vertex positions.
    pub verts: Vec<DVec3>,
    /// Triangles as vertex indices.
    pub faces: Vec<[u32; 3]>,
}

/// A regular tetrahedron (circumradius 1) with every face split into 4^`levels` coplanar triangles by
/// midpoint subdivision: 4 · 4^levels faces (1024 for `levels` = 4).
pub fn subdivided_tetrahedron(levels: u32) -> Mesh {
    let s = 1.0 / 3f64.sqrt();
    let mut mesh = Mesh {
        verts: vec![
            DVec3::new(s, s, s),
            DVec3::new(s, -s, -s),
            DVec3::new(-s, s, -s),
            DVec3::new(-s, -s, s),
        ],
        faces: vec![[0, 1, 2], [0, 3, 1], [0, 2, 3], [1, 3, 2]],
    };
    for _ in 0..levels {
        mesh = subdivide(&mesh);
    }
    orient_outward(mesh)
}

/// A unit latitude/longitude sphere with `rings` ≥ 2 latitude bands and `segments` ≥ 3 meridians:
/// 2 · segments · (rings − 1) faces (26 112 for 103 × 128).
pub fn uv_sphere(rings: u32, segments: u32) -> Mesh {
    let (rings, segments) = (rings.max(2), segments.max(3));
    let mut verts = vec![DVec3::Y];
    for r in 1..rings {
        let theta = std::f64::consts::PI * r as f64 / rings as f64;
        for s in 0..segments {
            let phi = std::f64::consts::TAU * s as f64 / segments as f64;
            verts.push(DVec3::new(
                theta.sin() * phi.cos(),
                theta.cos(),
                theta.sin() * phi.sin(),
            ));
        }
    }
    verts.push(DVec3::NEG_Y);
    let bottom = verts.len() as u32 - 1;
    let ring = |r: u32, s: u32| 1 + (r - 1) * segments + s % segments;
    let mut faces = Vec::new();
    for s in 0..segments {
        faces.push([0, ring(1, s), ring(1, s + 1)]);
        for r in 1..rings - 1 {
            let (a, b, c, d) = (
                ring(r, s),
                ring(r, s + 1),
                ring(r + 1, s),
                ring(r + 1, s + 1),
            );
            faces.push([a, c, b]);
            faces.push([b, c, d]);
        }
        faces.push([ring(rings - 1, s), bottom, ring(rings - 1, s + 1)]);
    }
    orient_outward(Mesh { verts, faces })
}

/// Splits every triangle into four at its edge midpoints (shared midpoints are shared vertices).
fn subdivide(mesh: &Mesh) -> Mesh {
    let mut verts = mesh.verts.clone();
    let mut mids = HashMap::new();
    let mut mid = |a: u32, b: u32| {
        *mids.entry((a.min(b), a.max(b))).or_insert_with(|| {
            let (p, q) = (verts[a as usize], verts[b as usize]);
            verts.push(0.5 * (p + q));
            verts.len() as u32 - 1
        })
    };
    let mut faces = Vec::with_capacity(mesh.faces.len() * 4);
    for &[a, b, c] in &mesh.faces {
        let (ab, bc, ca) = (mid(a, b), mid(b, c), mid(c, a));
        faces.extend([[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]);
    }
    Mesh { verts, faces }
}

/// Flips faces whose normal points towards the origin (the meshes here are star-shaped about it).
fn orient_outward(mut mesh: Mesh) -> Mesh {
    for f in &mut mesh.faces {
        let [p, q, r] = f.map(|v| mesh.verts[v as usize]);
        let n = (q - p).cross(r - p);
        if n.dot(p + q + r) < 0.0 {
            f.swap(1, 2);
        }
    }
    mesh
}
