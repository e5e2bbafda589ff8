//! Latent markers (thesis Sec 3.4): a marker lives in the orthonormal frame of its nearest
//! triangle in the latent (rest) pose, Eq 3.2, and starts at a vertex pushed out along the
//! vertex normal, Eq 3.1. All maps come with analytic Jacobians for the energies.

use glam::{DMat3, DVec3};

use crate::surface;

/// `d[k][j]`: derivative of a quantity w.r.t. coordinate `j` of triangle vertex `k`.
pub type VertexGrad<T> = [[T; 3]; 3];

/// Orthonormal frame of a triangle `(p0, p1, p2)`: origin `p0`, axes (columns) the unit normal
/// `n`, the unit edge `e = (p1 - p0)/|p1 - p0|` and `c = n × e` (Fig 3-2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TriangleFrame {
    /// Frame origin, the triangle's first vertex.
    pub origin: DVec3,
    /// Columns `n`, `e`, `c`; a rotation matrix.
    pub axes: DMat3,
}

impl TriangleFrame {
    /// The frame of triangle `p` (no derivatives: what simulating a marker needs).
    pub fn new(p: [DVec3; 3]) -> Self {
        let u = p[1] - p[0];
        let e = unit(u);
        let n = unit(u.cross(p[2] - p[0]));
        TriangleFrame {
            origin: p[0],
            axes: DMat3::from_cols(n, e, n.cross(e)),
        }
    }

    /// The frame and the derivatives of its axes w.r.t. every vertex coordinate (the origin's
    /// derivative is the identity on `p0`).
    pub fn with_derivatives(p: [DVec3; 3]) -> (Self, VertexGrad<DMat3>) {
        let frame = Self::new(p);
        let u = p[1] - p[0];
        let v = p[2] - p[0];
        let (n, e) = (frame.axes.x_axis, frame.axes.y_axis);
        let (_, de_du) = normalize_with_jacobian(u);
        let (_, dn_dm) = normalize_with_jacobian(u.cross(v));
        let mut grads = [[DMat3::ZERO; 3]; 3];
        for (k, grad_k) in grads.iter_mut().enumerate() {
            // du, dv per unit step of vertex k: p1 moves u, p2 moves v, p0 moves both back.
            let (su, sv) = match k {
                0 => (-1.0, -1.0),
                1 => (1.0, 0.0),
                _ => (0.0, 1.0),
            };
            for (j, grad) in grad_k.iter_mut().enumerate() {
                let unit = DVec3::AXES[j];
                let du = unit * su;
                let dv = unit * sv;
                let de = de_du * du;
                let dn = dn_dm * (du.cross(v) + u.cross(dv));
                let dc = dn.cross(e) + n.cross(de);
                *grad = DMat3::from_cols(dn, de, dc);
            }
        }
        (frame, grads)
    }

    /// Coordinates of world point `x` in this frame.
    pub fn to_local(&self, x: DVec3) -> DVec3 {
        self.axes.transpose() * (x - self.origin)
    }

    /// World point with local coordinates `w`.
    pub fn to_world(&self, w: DVec3) -> DVec3 {
        self.origin + self.axes * w
    }
}

/// `x / |x|` (zero-safe).
fn unit(x: DVec3) -> DVec3 {
    x / x.length().max(f64::MIN_POSITIVE)
}

/// `x / |x|` and its 3×3 Jacobian `(I - x̂ x̂ᵀ)/|x|`.
pub fn normalize_with_jacobian(x: DVec3) -> (DVec3, DMat3) {
    let len = x.length().max(f64::MIN_POSITIVE);
    let u = unit(x);
    let jac = (DMat3::IDENTITY - outer(u, u)) * (1.0 / len);
    (u, jac)
}

/// Outer product `a bᵀ`.
pub fn outer(a: DVec3, b: DVec3) -> DMat3 {
    DMat3::from_cols(a * b.x, a * b.y, a * b.z)
}

/// Simulated marker of Eq 3.2 with its derivatives: the latent marker `m̃` is expressed in the
/// frame of its triangle in the latent pose (`rest`) and mapped through the same triangle in
/// the observed pose (`posed`).
#[derive(Clone, Copy, Debug)]
pub struct Transfer {
    /// `m̂`, the simulated marker.
    pub position: DVec3,
    /// `∂m̂/∂m̃`, a rotation.
    pub d_latent: DMat3,
    /// `∂m̂/∂rest[k][j]`.
    pub d_rest: VertexGrad<DVec3>,
    /// `∂m̂/∂posed[k][j]`.
    pub d_posed: VertexGrad<DVec3>,
}

/// Eq 3.2: `m̂ = B(posed) B(rest)⁻¹ m̃` with all derivatives.
pub fn transfer(rest: [DVec3; 3], posed: [DVec3; 3], latent: DVec3) -> Transfer {
    let (f0, d0) = TriangleFrame::with_derivatives(rest);
    let (ft, dt) = TriangleFrame::with_derivatives(posed);
    let rel = latent - f0.origin;
    let w = f0.axes.transpose() * rel;
    let position = ft.to_world(w);
    let d_latent = ft.axes * f0.axes.transpose();
    let mut d_rest = [[DVec3::ZERO; 3]; 3];
    let mut d_posed = [[DVec3::ZERO; 3]; 3];
    for k in 0..3 {
        for j in 0..3 {
            let mut dw = d0[k][j].transpose() * rel;
            if k == 0 {
                dw -= f0.axes.transpose() * DVec3::AXES[j];
            }
            d_rest[k][j] = ft.axes * dw;
            let mut dp = dt[k][j] * w;
            if k == 0 {
                dp += DVec3::AXES[j];
            }
            d_posed[k][j] = dp;
        }
    }
    Transfer {
        position,
        d_latent,
        d_rest,
        d_posed,
    }
}

/// A marker fixed to a triangle by its frame coordinates: what stage II carries per marker.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Attachment {
    /// Face index into the model's faces.
    pub face: usize,
    /// Coordinates in the face's [`TriangleFrame`].
    pub coords: DVec3,
}

impl Attachment {
    /// Attach world point `latent` to `face`, whose rest-pose corners are `rest`.
    pub fn new(face: usize, rest: [DVec3; 3], latent: DVec3) -> Self {
        Attachment {
            face,
            coords: TriangleFrame::new(rest).to_local(latent),
        }
    }

    /// The marker on the triangle `posed`.
    pub fn position(&self, posed: [DVec3; 3]) -> DVec3 {
        TriangleFrame::new(posed).to_world(self.coords)
    }

    /// The marker on the triangle `posed` and `∂m̂/∂posed[k][j]`.
    pub fn simulate(&self, posed: [DVec3; 3]) -> (DVec3, VertexGrad<DVec3>) {
        let (f, d) = TriangleFrame::with_derivatives(posed);
        let mut grad = [[DVec3::ZERO; 3]; 3];
        for k in 0..3 {
            for j in 0..3 {
                grad[k][j] = d[k][j] * self.coords;
                if k == 0 {
                    grad[k][j] += DVec3::AXES[j];
                }
            }
        }
        (f.to_world(self.coords), grad)
    }
}

/// Area-weighted vertex normal from the faces around a vertex, with its derivative w.r.t.
/// every coordinate of every corner of those faces: `(normal, [(vertex, [∂N/∂x, ∂N/∂y, ∂N/∂z])])`.
pub fn vertex_normal(
    vertices: &impl Fn(u32) -> DVec3,
    ring: &[[u32; 3]],
) -> (DVec3, Vec<(u32, [DVec3; 3])>) {
    let mut sum = DVec3::ZERO;
    for f in ring {
        let [a, b, c] = f.map(vertices);
        sum += (b - a).cross(c - a);
    }
    let (n, jac) = normalize_with_jacobian(sum);
    let mut grads: Vec<(u32, [DVec3; 3])> = Vec::new();
    for f in ring {
        let [a, b, c] = f.map(vertices);
        for (corner, &vid) in f.iter().enumerate() {
            let mut g = [DVec3::ZERO; 3];
            for (j, gj) in g.iter_mut().enumerate() {
                let e = DVec3::AXES[j];
                let dm = match corner {
                    0 => (-e).cross(c - a) + (b - a).cross(-e),
                    1 => e.cross(c - a),
                    _ => (b - a).cross(e),
                };
                *gj = jac * dm;
            }
            match grads.iter_mut().find(|(v, _)| *v == vid) {
                Some((_, acc)) => (0..3).for_each(|j| acc[j] += g[j]),
                None => grads.push((vid, g)),
            }
        }
    }
    (n, grads)
}

/// Index of the face nearest to `x` (brute force over all faces) and its signed distance.
pub fn nearest_face(
    vertices: &impl Fn(u32) -> DVec3,
    faces: &[[u32; 3]],
    candidates: impl IntoIterator<Item = usize>,
    x: DVec3,
) -> Option<(usize, f64)> {
    let mut best: Option<(usize, f64)> = None;
    for fi in candidates {
        let p = faces[fi].map(vertices);
        let d = surface::closest_point(x, p).distance;
        if best.is_none_or(|(_, bd)| d < bd) {
            best = Some((fi, d));
        }
    }
    best
}
