//! Per-vertex brightness `A` (thesis Sec 4.3): albedo × light colour × a scalar light term on
//! vertex normals, with Jacobians w.r.t. vertices, light parameters and albedo.
//!
//! Two light models: 9-coefficient real spherical harmonics (`b = Σ cᵢ Yᵢ(n)`) and a Lambertian
//! point light (`b = max(0, n · (L − v)/|L − v|)`). Every model's parameter vector ends with
//! the RGB light colour.

use bodykit_autodiff::sparse::Csr;
use glam::DVec3;

use crate::normals::vertex_normals;
use crate::DrError;

/// Per-vertex colours and, when asked for, their Jacobians (rows `3v + c`).
#[derive(Clone, Debug)]
pub struct Shading {
    /// Brightness `A` per vertex, RGB.
    pub colors: Vec<[f64; 3]>,
    /// `∂A/∂V`, `3N × 3N`.
    pub d_verts: Option<Csr>,
    /// `∂A/∂light params`, `3N × num_params`.
    pub d_params: Option<Csr>,
    /// `∂A/∂albedo`, `3N × 3N` diagonal.
    pub d_albedo: Option<Csr>,
}

/// Scalar light term of one vertex: value and gradients w.r.t. its unit normal, its position
/// and the model's own parameters (all but the colour).
#[derive(Clone, Debug, PartialEq)]
pub struct LightTerm {
    /// The term `b`.
    pub b: f64,
    /// `∂b/∂n`.
    pub db_dn: DVec3,
    /// `∂b/∂v` (direct, not through the normal).
    pub db_dv: DVec3,
    /// `∂b/∂params` without the colour.
    pub db_dp: Vec<f64>,
}

/// A light model: `A_vc = albedo_vc · colour_c · b(n_v, v_v; params)`.
pub trait Light {
    /// Length of [`Light::params`] (including the trailing three colour values).
    fn num_params(&self) -> usize;
    /// Current parameters, colour last.
    fn params(&self) -> Vec<f64>;
    /// Replaces the parameters; errors on a wrong length.
    fn set_params(&mut self, p: &[f64]) -> Result<(), DrError>;
    /// Light term of vertex `v` with unit normal `n`.
    fn term(&self, n: DVec3, v: DVec3) -> LightTerm;
    /// A boxed copy (for parameter updates behind `dyn Light`).
    fn boxed_clone(&self) -> Box<dyn Light>;

    /// Shades the mesh: per-vertex colours and optionally their Jacobians.
    fn shade(
        &self,
        v: &[DVec3],
        faces: &[[u32; 3]],
        albedo: &[[f64; 3]],
        jacobian: bool,
    ) -> Result<Shading, DrError> {
        shade(self, v, faces, albedo, jacobian)
    }
}

fn shade<L: Light + ?Sized>(
    light: &L,
    v: &[DVec3],
    faces: &[[u32; 3]],
    albedo: &[[f64; 3]],
    jacobian: bool,
) -> Result<Shading, DrError> {
    if albedo.len() != v.len() {
        return Err(DrError::invalid(
            "albedo",
            format!(
                "expected {} colours (one per vertex), found {}",
                v.len(),
                albedo.len()
            ),
        ));
    }
    let p = light.params();
    if p.iter().any(|x| !x.is_finite()) {
        return Err(DrError::invalid(
            "light parameters",
            format!("not finite: {p:?}"),
        ));
    }
    let color = [p[p.len() - 3], p[p.len() - 2], p[p.len() - 1]];
    let normals = vertex_normals(v, faces)?;
    let terms: Vec<LightTerm> = normals
        .normals
        .iter()
        .zip(v)
        .map(|(&n, &x)| light.term(n, x))
        .collect();
    let colors = terms
        .iter()
        .zip(albedo)
        .map(|(t, a)| std::array::from_fn(|c| a[c] * color[c] * t.b))
        .collect();
    if !jacobian {
        return Ok(Shading {
            colors,
            d_verts: None,
            d_params: None,
            d_albedo: None,
        });
    }
    let n = v.len();
    let np = p.len();
    // ∂b_v/∂V through the normals, plus the direct term; then scale per channel.
    let g: Vec<DVec3> = terms.iter().map(|t| t.db_dn).collect();
    let mut db_dv = normals.pullback(v, faces, &g);
    for (i, t) in terms.iter().enumerate() {
        db_dv.extend((0..3).map(|k| (i, 3 * i + k, t.db_dv[k])));
    }
    let scale = |i: usize, c: usize| albedo[i][c] * color[c];
    let dv: Vec<_> = db_dv
        .iter()
        .flat_map(|&(i, col, x)| (0..3).map(move |c| (3 * i + c, col, x * scale(i, c))))
        .collect();
    let mut dp = Vec::with_capacity(3 * n * np);
    let mut da = Vec::with_capacity(3 * n);
    for (i, t) in terms.iter().enumerate() {
        for c in 0..3 {
            let row = 3 * i + c;
            dp.extend(
                t.db_dp
                    .iter()
                    .enumerate()
                    .map(|(j, &x)| (row, j, x * scale(i, c))),
            );
            dp.push((row, np - 3 + c, albedo[i][c] * t.b));
            da.push((row, row, color[c] * t.b));
        }
    }
    Ok(Shading {
        colors,
        d_verts: Some(Csr::from_triplets(3 * n, 3 * n, &dv)?),
        d_params: Some(Csr::from_triplets(3 * n, np, &dp)?),
        d_albedo: Some(Csr::from_triplets(3 * n, 3 * n, &da)?),
    })
}

fn check_len(context: &str, expected: usize, p: &[f64]) -> Result<(), DrError> {
    if p.len() == expected {
        Ok(())
    } else {
        Err(DrError::invalid(
            context,
            format!("expected {expected} parameters, found {}", p.len()),
        ))
    }
}

/// Real spherical-harmonics lighting of bands 0–2 (9 coefficients) on unit vertex normals.
#[derive(Clone, Debug, PartialEq)]
pub struct SphericalHarmonics {
    /// Coefficients of `Y00, Y1−1, Y10, Y11, Y2−2, Y2−1, Y20, Y21, Y22`.
    pub coeffs: [f64; 9],
    /// RGB light colour.
    pub color: [f64; 3],
}

/// The 9 orthonormal real SH basis functions at unit vector `n` and their gradients.
pub fn sh_basis(n: DVec3) -> ([f64; 9], [DVec3; 9]) {
    const C0: f64 = 0.282_094_791_773_878_1; // 1/(2√π)
    const C1: f64 = 0.488_602_511_902_919_9; // √3/(2√π)
    const C2: f64 = 1.092_548_430_592_079_2; // √15/(2√π)
    const C3: f64 = 0.315_391_565_252_52; // √5/(4√π)
    const C4: f64 = 0.546_274_215_296_039_6; // √15/(4√π)
    let DVec3 { x, y, z } = n;
    (
        [
            C0,
            C1 * y,
            C1 * z,
            C1 * x,
            C2 * x * y,
            C2 * y * z,
            C3 * (3.0 * z * z - 1.0),
            C2 * x * z,
            C4 * (x * x - y * y),
        ],
        [
            DVec3::ZERO,
            DVec3::new(0.0, C1, 0.0),
            DVec3::new(0.0, 0.0, C1),
            DVec3::new(C1, 0.0, 0.0),
            DVec3::new(C2 * y, C2 * x, 0.0),
            DVec3::new(0.0, C2 * z, C2 * y),
            DVec3::new(0.0, 0.0, 6.0 * C3 * z),
            DVec3::new(C2 * z, 0.0, C2 * x),
            DVec3::new(2.0 * C4 * x, -2.0 * C4 * y, 0.0),
        ],
    )
}

impl Light for SphericalHarmonics {
    fn num_params(&self) -> usize {
        12
    }
    fn params(&self) -> Vec<f64> {
        self.coeffs.iter().chain(&self.color).copied().collect()
    }
    fn set_params(&mut self, p: &[f64]) -> Result<(), DrError> {
        check_len("spherical harmonics", 12, p)?;
        self.coeffs.copy_from_slice(&p[..9]);
        self.color.copy_from_slice(&p[9..]);
        Ok(())
    }
    fn boxed_clone(&self) -> Box<dyn Light> {
        Box::new(self.clone())
    }
    fn term(&self, n: DVec3, _v: DVec3) -> LightTerm {
        let (y, dy) = sh_basis(n);
        let db_dn = |k: usize| (0..9).map(|i| self.coeffs[i] * dy[i][k]).sum();
        LightTerm {
            b: self.coeffs.iter().zip(&y).map(|(c, y)| c * y).sum(),
            db_dn: DVec3::new(db_dn(0), db_dn(1), db_dn(2)),
            db_dv: DVec3::ZERO,
            db_dp: y.to_vec(),
        }
    }
}

/// A Lambertian point light at `position` (world coordinates, no distance falloff).
#[derive(Clone, Debug, PartialEq)]
pub struct PointLight {
    /// Light position, metres.
    pub position: DVec3,
    /// RGB light colour.
    pub color: [f64; 3],
}

impl Light for PointLight {
    fn num_params(&self) -> usize {
        6
    }
    fn params(&self) -> Vec<f64> {
        self.position
            .as_ref()
            .iter()
            .chain(&self.color)
            .copied()
            .collect()
    }
    fn set_params(&mut self, p: &[f64]) -> Result<(), DrError> {
        check_len("point light", 6, p)?;
        self.position = DVec3::from_slice(p);
        self.color.copy_from_slice(&p[3..]);
        Ok(())
    }
    fn boxed_clone(&self) -> Box<dyn Light> {
        Box::new(self.clone())
    }
    fn term(&self, n: DVec3, v: DVec3) -> LightTerm {
        let dark = LightTerm {
            b: 0.0,
            db_dn: DVec3::ZERO,
            db_dv: DVec3::ZERO,
            db_dp: vec![0.0; 3],
        };
        let d = self.position - v;
        let len = d.length();
        if len == 0.0 {
            return dark;
        }
        let l = d / len;
        let b = n.dot(l);
        if b <= 0.0 {
            return dark;
        }
        // ∂b/∂L = (I − l lᵀ) n / |d| = (n − b l)/|d|; ∂b/∂v = −∂b/∂L
        let db_dl = (n - b * l) / len;
        LightTerm {
            b,
            db_dn: l,
            db_dv: -db_dl,
            db_dp: db_dl.as_ref().to_vec(),
        }
    }
}
