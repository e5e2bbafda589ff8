//! A small test body: the 24-joint SMPL tree with a cylinder around every bone, four shape
//! directions (scale, limb thickness, leg length, shoulder width) and rigid skinning. It has a
//! few hundred vertices, so MoSh tests on it run in seconds.
#![allow(dead_code)]

use bodykit_mosh::energy::Placement;
use bodykit_smpl::joints::PARENTS;
use bodykit_smpl::{Gender, Model};
use glam::DVec3;

/// Rest joint positions (metres, y up, facing +z, +x the body's left).
const JOINTS: [[f64; 3]; 24] = [
    [0.0, 0.95, 0.0],
    [0.09, 0.88, 0.0],
    [-0.09, 0.88, 0.0],
    [0.0, 1.05, 0.0],
    [0.10, 0.50, 0.0],
    [-0.10, 0.50, 0.0],
    [0.0, 1.18, 0.0],
    [0.10, 0.09, 0.0],
    [-0.10, 0.09, 0.0],
    [0.0, 1.30, 0.0],
    [0.10, 0.03, 0.10],
    [-0.10, 0.03, 0.10],
    [0.0, 1.50, 0.0],
    [0.07, 1.42, 0.0],
    [-0.07, 1.42, 0.0],
    [0.0, 1.60, 0.0],
    [0.18, 1.43, 0.0],
    [-0.18, 1.43, 0.0],
    [0.45, 1.43, 0.0],
    [-0.45, 1.43, 0.0],
    [0.70, 1.43, 0.0],
    [-0.70, 1.43, 0.0],
    [0.80, 1.43, 0.0],
    [-0.80, 1.43, 0.0],
];

/// End points of the leaf joints' bones.
fn leaf_end(j: usize) -> Option<[f64; 3]> {
    match j {
        10 => Some([0.10, 0.03, 0.20]),
        11 => Some([-0.10, 0.03, 0.20]),
        15 => Some([0.0, 1.78, 0.0]),
        22 => Some([0.90, 1.43, 0.0]),
        23 => Some([-0.90, 1.43, 0.0]),
        _ => None,
    }
}

/// Radius of the cylinder around the bone starting at joint `j`.
fn radius(j: usize) -> f64 {
    match j {
        0 | 3 | 6 | 9 => 0.13,
        1 | 2 => 0.08,
        4 | 5 => 0.055,
        7 | 8 | 10 | 11 => 0.04,
        12 => 0.05,
        13 | 14 => 0.05,
        15 => 0.09,
        16 | 17 => 0.045,
        18 | 19 => 0.038,
        _ => 0.03,
    }
}

const RING: usize = 10;
const RINGS: usize = 5;

/// The toy model.
pub fn toy_model() -> Model {
    let mut bones: Vec<(usize, DVec3, DVec3)> = Vec::new();
    for (j, &joint) in JOINTS.iter().enumerate() {
        let start = DVec3::from_array(joint);
        for c in (0..24).filter(|&c| PARENTS[c] == Some(j)) {
            bones.push((j, start, DVec3::from_array(JOINTS[c])));
        }
        if let Some(e) = leaf_end(j) {
            bones.push((j, start, DVec3::from_array(e)));
        }
    }
    let nb = 4;
    let mut verts = Vec::new();
    let mut shapedirs = Vec::new();
    let mut weights = Vec::new();
    let mut faces = Vec::new();
    let mut regressor: Vec<Vec<(u32, f64)>> = vec![Vec::new(); 24];
    for &(j, a, b) in &bones {
        let axis = (b - a).normalize();
        let u = axis.any_orthonormal_vector();
        let w = axis.cross(u);
        let base = verts.len() as u32;
        for r in 0..RINGS {
            let centre = a.lerp(b, r as f64 / (RINGS - 1) as f64);
            for s in 0..RING {
                let ang = std::f64::consts::TAU * s as f64 / RING as f64;
                let radial = u * ang.cos() + w * ang.sin();
                let p = centre + radial * radius(j);
                verts.push(p);
                let leg = if p.y < 0.9 { (p.y - 0.9) / 0.9 } else { 0.0 };
                let shoulder = if p.y > 1.35 && p.x.abs() > 0.07 {
                    p.x.signum()
                } else {
                    0.0
                };
                let dirs = [
                    p * 0.04,
                    radial * 0.01,
                    DVec3::new(0.0, 0.05 * leg, 0.0),
                    DVec3::new(0.02 * shoulder, 0.0, 0.0),
                ];
                for c in 0..3 {
                    shapedirs.extend(dirs.iter().map(|d| d[c]));
                }
                let mut wrow = vec![0.0; 24];
                wrow[j] = 1.0;
                weights.extend(wrow);
            }
        }
        if regressor[j].is_empty() {
            regressor[j] = (0..RING as u32)
                .map(|s| (base + s, 1.0 / RING as f64))
                .collect();
        }
        for r in 0..RINGS as u32 - 1 {
            for s in 0..RING as u32 {
                let s1 = (s + 1) % RING as u32;
                let v00 = base + r * RING as u32 + s;
                let v01 = base + r * RING as u32 + s1;
                let v10 = base + (r + 1) * RING as u32 + s;
                let v11 = base + (r + 1) * RING as u32 + s1;
                faces.push([v00, v01, v11]);
                faces.push([v00, v11, v10]);
            }
        }
    }
    let n = verts.len();
    let model = Model {
        v_template: verts,
        faces,
        shapedirs,
        num_betas: nb,
        posedirs: vec![0.0; 3 * n * 9 * 23],
        j_regressor: regressor,
        weights,
        parents: PARENTS.to_vec(),
        joint_names: (0..24).map(|j| format!("joint{j}")).collect(),
        gender: Gender::Neutral,
        source: "toy".into(),
        family: Default::default(),
    };
    Model::new(model).expect("toy model is valid")
}

/// About 40 markers spread over the toy body: on the middle ring of most bones.
pub fn toy_markers(model: &Model) -> (Vec<String>, Vec<Placement>) {
    let per_bone = RING * RINGS;
    let bones = model.num_vertices() / per_bone;
    let mut labels = Vec::new();
    let mut placements = Vec::new();
    for bone in 0..bones {
        for (k, s) in [0usize, 5].into_iter().enumerate() {
            if (bone + k) % 2 == 1 && bone % 3 != 0 {
                continue;
            }
            let v = bone * per_bone + 2 * RING + s;
            labels.push(format!("M{bone}_{s}"));
            placements.push(Placement {
                vertex: v as u32,
                distance: 0.0095,
            });
        }
    }
    (labels, placements)
}
