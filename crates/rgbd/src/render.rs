//! One body of a parameter file seen by one camera, as `bodykit render` draws it: lit grey (a
//! fixed spherical-harmonics light on a uniform albedo) and, if asked, its camera-space depth,
//! written as an 8-bit colour PNG and a 16-bit millimetre depth PNG.
//!
//! It lives here, not in `bodykit-dr` (which knows triangles, not bodies), because this crate
//! already joins the body model to the renderer and writes the same PNGs for its captures.

use std::path::Path;

use bodykit_dr::raster::Choice;
use bodykit_dr::render::{Attributes, Renderer};
use bodykit_dr::{Camera, Image, Light, SphericalHarmonics};
use bodykit_smpl::{Model, Params, Skinning};
use glam::DVec3;

use crate::error::RgbdError;

/// The light of the grey render: mostly ambient, brighter from above (+y), then +x and the
/// front (+z).
const LIGHT: SphericalHarmonics = SphericalHarmonics {
    coeffs: [2.2, 0.6, 0.3, 0.4, 0.0, 0.0, 0.0, 0.0, 0.0],
    color: [1.0; 3],
};

/// The albedo of every vertex.
const ALBEDO: [f64; 3] = [0.75; 3];

/// Where [`render_first_body`] writes: the colour PNG and, if any, the depth PNG (each atomic,
/// `-` for stdout).
#[derive(Clone, Copy, Debug)]
pub struct PngOutputs<'a> {
    /// 8-bit RGB.
    pub color: &'a Path,
    /// 16-bit greyscale, millimetres, 0 where no body is.
    pub depth: Option<&'a Path>,
}

/// The grey image of a body and, if asked, its depth (metres, 0 where no body is).
#[derive(Clone, Debug)]
pub struct BodyImages {
    /// RGB, values in [0, 1].
    pub color: Image,
    /// One channel, camera-space z.
    pub depth: Option<Image>,
}

impl BodyImages {
    /// Renders `vertices` (indexed by `renderer`'s faces) seen by `camera`.
    pub fn render(
        renderer: &Renderer,
        camera: &Camera,
        vertices: &[DVec3],
        with_depth: bool,
    ) -> Result<BodyImages, RgbdError> {
        let albedo = vec![ALBEDO; vertices.len()];
        let shading = LIGHT.shade(vertices, &renderer.faces, &albedo, false)?;
        let colors = shading.colors.concat();
        let attrs = Attributes::PerVertex {
            values: &colors,
            channels: 3,
        };
        let color = renderer.render(camera, vertices, attrs)?.image;
        let depth = with_depth
            .then(|| renderer.render(camera, vertices, Attributes::Depth))
            .transpose()?
            .map(|f| f.image);
        Ok(BodyImages { color, depth })
    }
}

/// Poses the first body of `params` with `model` (LBS), renders it through `camera` with the
/// rasteriser `rasterizer` names, and writes its PNGs to `out` (depth only when `out` asks).
pub fn render_first_body(
    model: &Model,
    params: &Params,
    camera: &Camera,
    rasterizer: Choice,
    out: &PngOutputs,
) -> Result<(), RgbdError> {
    if params.num_bodies() == 0 {
        return Err(RgbdError::NoBodies(params.source.clone()));
    }
    let posed = model.forward(&params.body(0, model)?, Skinning::Lbs)?;
    let renderer = Renderer::new(model.faces.clone(), rasterizer.open()?);
    let images = BodyImages::render(&renderer, camera, &posed.vertices, out.depth.is_some())?;
    bodykit_io::atomic::write_bytes(out.color, &images.color.encode_png()?)?;
    if let (Some(path), Some(depth)) = (out.depth, &images.depth) {
        bodykit_io::atomic::write_bytes(path, &depth.encode_depth_png_mm()?)?;
    }
    Ok(())
}
