//! Vertex normals and lighting Jacobians (w.r.t. vertices, light parameters, albedo) against
//! central finite differences.

use bodykit_autodiff::{compare, fd_jacobian};
use bodykit_dr::light::sh_basis;
use bodykit_dr::normals::vertex_normals;
use bodykit_dr::raster::meshes::uv_sphere;
use bodykit_dr::{Light, PointLight, SphericalHarmonics};
use glam::DVec3;

fn mesh() -> (Vec<DVec3>, Vec<[u32; 3]>) {
    let m = uv_sphere(5, 6);
    // Bumpy so that normals are not radial.
    let v = m
        .verts
        .iter()
        .enumerate()
        .map(|(i, &p)| p * (1.0 + 0.1 * (i as f64 * 1.7).sin()))
        .collect();
    (v, m.faces)
}

fn to_verts(x: &[f64]) -> Vec<DVec3> {
    x.chunks_exact(3).map(DVec3::from_slice).collect()
}

fn to_colors(x: &[f64]) -> Vec<[f64; 3]> {
    x.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect()
}

fn flat(points: &[DVec3]) -> Vec<f64> {
    points.iter().flat_map(|p| p.to_array()).collect()
}

#[test]
fn normal_jacobian_matches_finite_differences() {
    let (v, f) = mesh();
    let n = vertex_normals(&v, &f).unwrap();
    for (a, p) in n.normals.iter().zip(&v) {
        assert!((a.length_squared() - 1.0).abs() < 1e-12);
        assert!(a.dot(*p) > 0.0, "normals point outward");
    }
    let j = n.jacobian(&v, &f).unwrap().to_dense();
    let fd = fd_jacobian(
        |x| flat(&vertex_normals(&to_verts(x), &f).unwrap().normals),
        &flat(&v),
        1e-6,
    );
    let d = compare(&j, &fd);
    assert!(d.max_abs < 1e-6, "{d:?}");
}

#[test]
fn sh_basis_gradient_matches_finite_differences() {
    let n = DVec3::new(0.3, -0.5, 0.8);
    let (_, g) = sh_basis(n);
    let fd = fd_jacobian(
        |x| sh_basis(DVec3::from_slice(x)).0.to_vec(),
        &n.to_array(),
        1e-6,
    );
    let d = compare(&flat(&g), &fd);
    assert!(d.max_abs < 1e-8, "{d:?}");
}

fn check_light(light: &mut dyn Light) {
    let (v, f) = mesh();
    let albedo: Vec<[f64; 3]> = (0..v.len())
        .map(|i| [0.4 + 0.01 * i as f64, 0.7, 0.5])
        .collect();
    let s = light.shade(&v, &f, &albedo, true).unwrap();
    assert!(
        s.colors.iter().flatten().any(|c| *c > 0.05),
        "light must reach the mesh"
    );
    let fd_v = fd_jacobian(
        |x| {
            light
                .shade(&to_verts(x), &f, &albedo, false)
                .unwrap()
                .colors
                .concat()
        },
        &flat(&v),
        1e-6,
    );
    let d = compare(&s.d_verts.unwrap().to_dense(), &fd_v);
    assert!(d.max_abs < 1e-5, "dA/dV {d:?}");
    let p0 = light.params();
    let fd_p = fd_jacobian(
        |p| {
            let mut l = light.boxed_clone();
            l.set_params(p).unwrap();
            l.shade(&v, &f, &albedo, false).unwrap().colors.concat()
        },
        &p0,
        1e-6,
    );
    let d = compare(&s.d_params.unwrap().to_dense(), &fd_p);
    assert!(d.max_abs < 1e-6, "dA/dlight {d:?}");
    let fd_a = fd_jacobian(
        |a| {
            light
                .shade(&v, &f, &to_colors(a), false)
                .unwrap()
                .colors
                .concat()
        },
        &albedo.concat(),
        1e-6,
    );
    let d = compare(&s.d_albedo.unwrap().to_dense(), &fd_a);
    assert!(d.max_abs < 1e-6, "dA/dalbedo {d:?}");
}

#[test]
fn spherical_harmonics_jacobians_match_finite_differences() {
    check_light(&mut SphericalHarmonics {
        coeffs: [0.8, 0.2, 0.5, -0.3, 0.1, 0.05, -0.1, 0.2, 0.15],
        color: [1.0, 0.8, 0.6],
    });
}

#[test]
fn point_light_jacobians_match_finite_differences() {
    check_light(&mut PointLight {
        position: DVec3::new(2.0, 3.0, 4.0),
        color: [0.9, 1.0, 0.7],
    });
}

#[test]
fn bad_light_input_is_rejected() {
    let (v, f) = mesh();
    let sh = SphericalHarmonics {
        coeffs: [1.0; 9],
        color: [1.0; 3],
    };
    assert!(sh
        .shade(&v, &f, &[[1.0; 3]], false)
        .unwrap_err()
        .to_string()
        .contains("one per vertex"));
    let bad_faces = vec![[0, 1, 10_000]];
    assert!(sh
        .shade(&v, &bad_faces, &vec![[1.0; 3]; v.len()], false)
        .unwrap_err()
        .to_string()
        .contains("10000"));
    let mut p = PointLight {
        position: DVec3::ZERO,
        color: [1.0; 3],
    };
    assert!(p.set_params(&[1.0; 4]).is_err());
}
