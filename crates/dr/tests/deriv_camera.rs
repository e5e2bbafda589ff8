//! Camera projection Jacobians (Sec 4.4.2): analytic ∂U/∂V and Jet-derived ∂U/∂C against
//! central finite differences, and OpenCV conventions.

use bodykit_autodiff::fd_jacobian;
use bodykit_dr::camera::{project_point, NUM_CAMERA_PARAMS};
use bodykit_dr::Camera;
use glam::DVec3;

fn camera() -> Camera {
    Camera {
        fx: 500.0,
        fy: 480.0,
        cx: 320.0,
        cy: 240.0,
        dist: [-0.2, 0.1, 0.003, -0.002, 0.02],
        rt: DVec3::new(0.1, -0.3, 0.2),
        t: DVec3::new(0.2, -0.1, 4.0),
        width: 640,
        height: 480,
    }
}

const POINTS: [DVec3; 4] = [
    DVec3::new(0.3, -0.2, 0.5),
    DVec3::new(-0.8, 0.6, -0.4),
    DVec3::ZERO,
    DVec3::new(1.2, 0.9, 0.3),
];

#[test]
fn point_jacobian_matches_finite_differences() {
    let cam = camera();
    for p in POINTS {
        let proj = cam.project(&[p]).unwrap();
        let fd = fd_jacobian(
            |x| {
                let q = cam.project(&[DVec3::from_slice(x)]).unwrap();
                vec![q.uv[0][0], q.uv[0][1], q.depth[0]]
            },
            &p.to_array(),
            1e-6,
        );
        let [du, dv] = proj.duv_dp[0];
        let analytic: Vec<f64> = [du, dv, proj.dz_dp[0]]
            .iter()
            .flat_map(|g| g.to_array())
            .collect();
        for (a, f) in analytic.iter().zip(&fd) {
            assert!(
                (a - f).abs() < 1e-4 * (1.0 + f.abs()),
                "dU/dV analytic {a} vs fd {f}"
            );
        }
    }
}

#[test]
fn camera_jacobian_matches_finite_differences() {
    let cam = camera();
    let jac = cam.param_jacobian(&POINTS);
    for (p, j) in POINTS.iter().zip(&jac) {
        let fd = fd_jacobian(
            |c| {
                let c: [f64; NUM_CAMERA_PARAMS] = c.try_into().unwrap();
                project_point(&c, p.to_array()).to_vec()
            },
            &cam.params(),
            1e-6,
        );
        for (a, f) in j.iter().flatten().zip(&fd) {
            assert!(
                (a - f).abs() < 1e-4 * (1.0 + f.abs()),
                "dU/dC analytic {a} vs fd {f}"
            );
        }
    }
}

#[test]
fn generic_and_analytic_projection_agree() {
    let cam = camera();
    let proj = cam.project(&POINTS).unwrap();
    for (i, p) in POINTS.iter().enumerate() {
        let g = project_point(&cam.params(), p.to_array());
        assert!((g[0] - proj.uv[i][0]).abs() < 1e-9 && (g[1] - proj.uv[i][1]).abs() < 1e-9);
        assert!((g[2] - proj.depth[i]).abs() < 1e-12);
    }
}

#[test]
fn pinhole_follows_opencv_pixel_convention() {
    // The optical axis hits the principal point; pixel (i, j) is centred at (u, v) = (i, j).
    let cam = Camera::pinhole(100.0, 5, 3);
    let p = cam
        .project(&[DVec3::new(0.0, 0.0, 2.0), DVec3::new(0.02, -0.04, 2.0)])
        .unwrap();
    assert_eq!(p.uv[0], [2.0, 1.0]);
    assert!((p.uv[1][0] - 3.0).abs() < 1e-12 && (p.uv[1][1] + 1.0).abs() < 1e-12);
}

#[test]
fn bad_points_and_cameras_are_rejected() {
    let cam = camera();
    let behind = [DVec3::new(0.0, 0.0, -10.0)];
    assert!(cam
        .project(&behind)
        .unwrap_err()
        .to_string()
        .contains("behind the camera"));
    let nan = [DVec3::new(f64::NAN, 0.0, 0.0)];
    assert!(cam
        .project(&nan)
        .unwrap_err()
        .to_string()
        .contains("not finite"));
    let mut bad = camera();
    bad.fx = 0.0;
    assert!(bad
        .project(&POINTS)
        .unwrap_err()
        .to_string()
        .contains("focal"));
    bad = camera();
    bad.width = 0;
    assert!(bad
        .project(&POINTS)
        .unwrap_err()
        .to_string()
        .contains("image size"));
    assert!(camera().with_params(&[1.0; 3]).is_err());
}
