//! Latent-marker and surface-distance geometry against finite differences and round trips.

use bodykit_autodiff::{compare, fd_jacobian};
use bodykit_mosh::latent::{self, Attachment, TriangleFrame};
use bodykit_mosh::surface;
use glam::DVec3;

fn tri(x: &[f64]) -> [DVec3; 3] {
    [
        DVec3::from_slice(&x[0..3]),
        DVec3::from_slice(&x[3..6]),
        DVec3::from_slice(&x[6..9]),
    ]
}

const P: [f64; 9] = [0.1, 0.2, -0.05, 0.35, 0.18, 0.02, 0.15, 0.45, 0.07];

#[test]
fn frame_is_orthonormal_and_its_derivatives_match_finite_differences() {
    let (f, d) = TriangleFrame::with_derivatives(tri(&P));
    let a = f.axes;
    assert!((a.transpose() * a - glam::DMat3::IDENTITY)
        .to_cols_array()
        .iter()
        .all(|v| v.abs() < 1e-12));
    assert!((a.determinant() - 1.0).abs() < 1e-12);
    let fd = fd_jacobian(
        |x| TriangleFrame::new(tri(x)).axes.to_cols_array().to_vec(),
        &P,
        1e-6,
    );
    let mut an = vec![0.0; 9 * 9];
    for k in 0..3 {
        for j in 0..3 {
            for (r, v) in d[k][j].to_cols_array().iter().enumerate() {
                an[r * 9 + 3 * k + j] = *v;
            }
        }
    }
    let diff = compare(&an, &fd);
    assert!(diff.max_abs < 1e-7, "{diff:?}");
}

#[test]
fn transfer_derivatives_match_finite_differences() {
    // x = [rest (9) | posed (9) | latent (3)]
    let posed = [0.5, 1.0, 0.3, 0.7, 1.1, 0.2, 0.55, 1.3, 0.45];
    let mut x: Vec<f64> = P.to_vec();
    x.extend_from_slice(&posed);
    x.extend_from_slice(&[0.2, 0.3, 0.01]);
    let f = |x: &[f64]| {
        latent::transfer(tri(&x[0..9]), tri(&x[9..18]), DVec3::from_slice(&x[18..21]))
            .position
            .to_array()
            .to_vec()
    };
    let t = latent::transfer(tri(&x[0..9]), tri(&x[9..18]), DVec3::from_slice(&x[18..21]));
    let mut an = vec![0.0; 3 * 21];
    for k in 0..3 {
        for j in 0..3 {
            for c in 0..3 {
                an[c * 21 + 3 * k + j] = t.d_rest[k][j][c];
                an[c * 21 + 9 + 3 * k + j] = t.d_posed[k][j][c];
            }
        }
    }
    for c in 0..3 {
        for j in 0..3 {
            an[c * 21 + 18 + j] = t.d_latent.col(j)[c];
        }
    }
    let diff = compare(&an, &fd_jacobian(f, &x, 1e-6));
    assert!(diff.max_abs < 1e-7, "{diff:?}");
}

#[test]
fn attachment_round_trip_is_identity_and_follows_rigid_motion() {
    let rest = tri(&P);
    let m = DVec3::new(0.21, 0.29, 0.03);
    let a = Attachment::new(0, rest, m);
    assert!(a.simulate(rest).0.distance(m) < 1e-14);
    // A rigid motion of the triangle moves the marker rigidly.
    let rot = glam::DMat3::from_axis_angle(DVec3::new(0.3, -0.5, 0.8).normalize(), 1.1);
    let shift = DVec3::new(0.4, -1.0, 2.0);
    let moved = rest.map(|p| rot * p + shift);
    assert!(a.simulate(moved).0.distance(rot * m + shift) < 1e-12);
    // Latent → world through `transfer` agrees with the attachment.
    let t = latent::transfer(rest, moved, m);
    assert!(t.position.distance(a.simulate(moved).0) < 1e-12);
}

#[test]
fn vertex_normal_derivatives_match_finite_differences() {
    // A fan of four triangles around vertex 0.
    let ring = [[0u32, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 1]];
    let x0 = [
        0.0, 0.0, 0.1, 1.0, 0.0, 0.0, 0.1, 1.0, 0.05, -1.0, 0.1, -0.1, 0.0, -1.0, 0.02,
    ];
    let f = |x: &[f64]| {
        let look = |v: u32| DVec3::from_slice(&x[3 * v as usize..3 * v as usize + 3]);
        latent::vertex_normal(&look, &ring).0.to_array().to_vec()
    };
    let look = |v: u32| DVec3::from_slice(&x0[3 * v as usize..3 * v as usize + 3]);
    let (n, grads) = latent::vertex_normal(&look, &ring);
    assert!((n.length() - 1.0).abs() < 1e-12);
    let mut an = vec![0.0; 3 * 15];
    for (v, g) in grads {
        for j in 0..3 {
            for c in 0..3 {
                an[c * 15 + 3 * v as usize + j] = g[j][c];
            }
        }
    }
    let diff = compare(&an, &fd_jacobian(f, &x0, 1e-6));
    assert!(diff.max_abs < 1e-7, "{diff:?}");
}

#[test]
fn signed_distance_matches_finite_differences_in_every_region() {
    let p = tri(&P);
    let centroid = (p[0] + p[1] + p[2]) / 3.0;
    let normal = (p[1] - p[0]).cross(p[2] - p[0]).normalize();
    let queries = [
        centroid + normal * 0.02, // face, outside
        centroid - normal * 0.03, // face, inside
        (p[0] + p[1]) * 0.5 + (p[0] + p[1] - 2.0 * p[2]) * 0.2 + normal * 0.01, // edge region
        p[0] + (p[0] - centroid) * 0.5 + normal * 0.01, // vertex region
    ];
    for q in queries {
        let mut x = q.to_array().to_vec();
        x.extend_from_slice(&P);
        let f = |x: &[f64]| {
            vec![surface::signed_distance(DVec3::from_slice(&x[0..3]), tri(&x[3..12])).value]
        };
        let d = surface::signed_distance(q, p);
        let mut an = d.d_point.to_array().to_vec();
        for k in 0..3 {
            an.extend_from_slice(&d.d_corners[k].to_array());
        }
        let diff = compare(&an, &fd_jacobian(f, &x, 1e-7));
        assert!(diff.max_abs < 1e-6, "query {q:?}: {diff:?}");
    }
    // Sign and magnitude on the face.
    let out = surface::signed_distance(centroid + normal * 0.02, p).value;
    let inside = surface::signed_distance(centroid - normal * 0.03, p).value;
    assert!((out - 0.02).abs() < 1e-12 && (inside + 0.03).abs() < 1e-12);
}

#[test]
fn closest_point_is_never_farther_than_any_sampled_triangle_point() {
    let p = tri(&P);
    let queries = [
        DVec3::new(0.5, 0.5, 0.5),
        DVec3::new(-0.2, 0.1, 0.0),
        DVec3::new(0.3, 0.9, -0.2),
    ];
    for q in queries {
        let cp = surface::closest_point(q, p);
        for i in 0..=20 {
            for j in 0..=(20 - i) {
                let (u, v) = (i as f64 / 20.0, j as f64 / 20.0);
                let s = p[0] * (1.0 - u - v) + p[1] * u + p[2] * v;
                assert!(cp.distance <= q.distance(s) + 1e-12);
            }
        }
    }
}
