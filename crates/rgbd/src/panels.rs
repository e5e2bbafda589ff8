//! The Fig 4-9 panels of a fit, one row per view: the observed colour image, the simulated one
//! (fitted albedo, light and colour offset), and the captured point cloud (person green,
//! scene grey) with the fitted body seen from 60° around the vertical.

use bodykit_autodiff::rotation::axis_angle_from_matrix;
use bodykit_smpl::Model;
use glam::{DMat3, DQuat, DVec3};

use crate::error::RgbdError;
use crate::fit::FitResult;
use crate::images::Capture;
use bodykit_dr::camera::Camera;
use bodykit_dr::image::Image;
use bodykit_dr::light::{Light, SphericalHarmonics};
use bodykit_dr::raster::CpuRasterizer;
use bodykit_dr::render::{Attributes, Renderer};

/// The side view's turn about the vertical through the body (radians).
const SIDE_ANGLE: f64 = std::f64::consts::FRAC_PI_3;
/// Only scene points within this distance of the body are drawn (metres).
const CLOUD_RADIUS: f64 = 1.5;

/// The panels as one image: `views` rows of three colour-camera-sized panels.
pub fn panels(model: &Model, capture: &Capture, result: &FitResult) -> Result<Image, RgbdError> {
    let cam = capture.cameras.color_at(result.color_offset);
    let (w, h) = (cam.width as usize, cam.height as usize);
    let renderer = Renderer::new(model.faces.clone(), Box::new(CpuRasterizer::default()));
    let light = SphericalHarmonics {
        coeffs: result.appearance.sh,
        color: [1.0; 3],
    };
    let mut out = Image::filled(3 * w, h * capture.num_views(), 3, 0.0);
    for i in 0..capture.num_views() {
        let verts = result.vertices(model, i)?;
        let shade = light.shade(&verts, &model.faces, &result.appearance.albedo, false)?;
        let values = shade.colors.concat();
        let simulated = renderer
            .render(
                &cam,
                &verts,
                Attributes::PerVertex {
                    values: &values,
                    channels: 3,
                },
            )?
            .image;
        let side = side_view(model, capture, result, i, &verts, &renderer)?;
        for (k, img) in [&capture.color[i], &simulated, &side]
            .into_iter()
            .enumerate()
        {
            out.paste(img, k * w, i * h);
        }
    }
    Ok(out)
}

/// Point cloud and fitted body of view `i` seen by the depth camera turned about the vertical
/// through the body's centre.
fn side_view(
    model: &Model,
    capture: &Capture,
    result: &FitResult,
    i: usize,
    verts: &[DVec3],
    renderer: &Renderer,
) -> Result<Image, RgbdError> {
    let depth_cam = &capture.cameras.depth;
    let centre = verts.iter().fold(DVec3::ZERO, |a, v| a + *v) / verts.len() as f64;
    let up = result.floor.normal;
    let turn = DMat3::from_quat(DQuat::from_axis_angle(up, SIDE_ANGLE));
    let r = depth_cam.rotation();
    let t = depth_cam.t + r * (centre - turn * centre);
    let view = Camera {
        rt: DVec3::from(axis_angle_from_matrix(
            &(r * turn).transpose().to_cols_array(),
        )),
        t,
        ..capture.cameras.color.clone()
    };
    let grey = SphericalHarmonics {
        coeffs: [2.5, 0.0, 0.5, 0.8, 0.0, 0.0, 0.0, 0.0, 0.0],
        color: [1.0; 3],
    };
    let shade = grey.shade(verts, &model.faces, &vec![[0.7; 3]; verts.len()], false)?;
    let values = shade.colors.concat();
    let mut img = renderer
        .render(
            &view,
            verts,
            Attributes::PerVertex {
                values: &values,
                channels: 3,
            },
        )?
        .image;
    let zbuf = renderer.render(&view, verts, Attributes::Depth)?.image;
    let mask = capture.person_mask(i);
    let depth = &capture.depth[i];
    let (w, h) = (img.width, img.height);
    let view_z = view.rotation().row(2);
    for (p, (&z, &person)) in depth.data.iter().zip(&mask).enumerate() {
        if z <= 0.0 {
            continue;
        }
        let (u, v) = ((p % depth.width) as f64, (p / depth.width) as f64);
        let world = depth_cam.unproject(u, v, z);
        if (world - centre).length() > CLOUD_RADIUS {
            continue;
        }
        let qz = view_z.dot(world) + view.t.z;
        if qz <= 0.0 {
            continue;
        }
        let proj = view.project(&[world])?;
        let (x, y) = (proj.uv[0][0].round(), proj.uv[0][1].round());
        if x < 0.0 || y < 0.0 || x >= w as f64 || y >= h as f64 {
            continue;
        }
        let q = y as usize * w + x as usize;
        let body = zbuf.data[q];
        if body > 0.0 && qz > body + 0.01 {
            continue;
        }
        let color = if person {
            [0.1, 0.9, 0.2]
        } else {
            [0.5, 0.5, 0.5]
        };
        img.put(x as usize, y as usize, color);
    }
    Ok(img)
}
