//! The procedural "earth" of the hello-world example (Fig 4-2): a UV sphere with per-corner
//! texture coordinates (seam-safe) and a synthetic map (oceans, continents, ice caps).

use bodykit_dr::image::Image;
use bodykit_dr::raster::meshes::uv_sphere;
use bodykit_dr::render::{Texture, TexturedSurface};
use bodykit_dr::DrError;
use glam::DVec3;

/// Vertices, faces and texture of a textured mesh.
pub type TexturedMesh = (Vec<DVec3>, Vec<[u32; 3]>, TexturedSurface);

/// Vertices and faces of a unit sphere plus its textured surface (`width × width/2` map).
pub fn earth(rings: u32, segments: u32, width: usize) -> Result<TexturedMesh, DrError> {
    let mesh = uv_sphere(rings, segments);
    let lon_lat = |p: &DVec3| {
        let u = 0.5 + p[2].atan2(p[0]) / std::f64::consts::TAU;
        let v = 0.5 + p[1].clamp(-1.0, 1.0).asin() / std::f64::consts::PI;
        [u, v]
    };
    let mut vt = Vec::with_capacity(3 * mesh.faces.len());
    for f in &mesh.faces {
        let mut uv = f.map(|i| lon_lat(&mesh.verts[i as usize]));
        // A face across the date line gets u > 1 on its western corners (the texture wraps);
        // pole corners take the mean longitude of the other two.
        let (lo, hi) = uv
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), t| (a.min(t[0]), b.max(t[0])));
        if hi - lo > 0.5 {
            uv.iter_mut()
                .filter(|t| t[0] < 0.5)
                .for_each(|t| t[0] += 1.0);
        }
        for k in 0..3 {
            let p = mesh.verts[f[k] as usize];
            if p[1].abs() > 1.0 - 1e-9 {
                uv[k][0] = (uv[(k + 1) % 3][0] + uv[(k + 2) % 3][0]) / 2.0;
            }
        }
        vt.extend(uv);
    }
    let ft = (0..mesh.faces.len() as u32)
        .map(|f| [3 * f, 3 * f + 1, 3 * f + 2])
        .collect();
    let texture = Texture::new(earth_map(width))?;
    Ok((mesh.verts, mesh.faces, TexturedSurface { texture, vt, ft }))
}

/// An equirectangular `width × width/2` RGB map: smooth "continents" from a few sinusoids,
/// blue oceans, white caps beyond ±65° latitude.
pub fn earth_map(width: usize) -> Image {
    let height = (width / 2).max(1);
    let mut img = Image::filled(width, height, 3, 0.0);
    for y in 0..height {
        let lat = std::f64::consts::PI * (0.5 - (y as f64 + 0.5) / height as f64);
        for x in 0..width {
            let lon = std::f64::consts::TAU * (x as f64 + 0.5) / width as f64;
            let land = (2.0 * lon).sin() * (3.0 * lat).cos()
                + 0.6 * (5.0 * lon + 1.0).sin() * (2.0 * lat + 0.5).sin()
                + 0.3 * (9.0 * lon).cos() * (7.0 * lat).sin();
            let t = ((land - 0.2) * 4.0).clamp(0.0, 1.0);
            let mut rgb = [0.1 + 0.35 * t, 0.25 + 0.4 * t, 0.7 - 0.5 * t];
            if lat.abs() > 65f64.to_radians() {
                rgb = [0.95, 0.95, 0.97];
            }
            for (c, v) in rgb.into_iter().enumerate() {
                let i = img.index(x, y, c);
                img.data[i] = v;
            }
        }
    }
    img
}
