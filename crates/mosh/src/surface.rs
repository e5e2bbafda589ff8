//! Signed distance from a point to a triangle mesh surface (the `r(x, S)` of Eq 3.4) with
//! analytic derivatives w.r.t. the point and the triangle corners.

use glam::DVec3;

/// Closest point of a triangle to a query point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClosestPoint {
    /// Barycentric coordinates of the closest point (non-negative, summing to one).
    pub bary: [f64; 3],
    /// The closest point itself.
    pub point: DVec3,
    /// Unsigned distance `|x - point|`.
    pub distance: f64,
}

/// Closest point on triangle `p` to `x` (Ericson, Real-Time Collision Detection, 5.1.5).
pub fn closest_point(x: DVec3, p: [DVec3; 3]) -> ClosestPoint {
    let [a, b, c] = p;
    let ab = b - a;
    let ac = c - a;
    let ap = x - a;
    let d1 = ab.dot(ap);
    let d2 = ac.dot(ap);
    let bary = if d1 <= 0.0 && d2 <= 0.0 {
        [1.0, 0.0, 0.0]
    } else {
        let bp = x - b;
        let d3 = ab.dot(bp);
        let d4 = ac.dot(bp);
        let cp = x - c;
        let d5 = ab.dot(cp);
        let d6 = ac.dot(cp);
        let vc = d1 * d4 - d3 * d2;
        let vb = d5 * d2 - d1 * d6;
        let va = d3 * d6 - d5 * d4;
        if d3 >= 0.0 && d4 <= d3 {
            [0.0, 1.0, 0.0]
        } else if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
            let v = d1 / (d1 - d3);
            [1.0 - v, v, 0.0]
        } else if d6 >= 0.0 && d5 <= d6 {
            [0.0, 0.0, 1.0]
        } else if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
            let w = d2 / (d2 - d6);
            [1.0 - w, 0.0, w]
        } else if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
            let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
            [0.0, 1.0 - w, w]
        } else {
            let denom = 1.0 / (va + vb + vc);
            let v = vb * denom;
            let w = vc * denom;
            [1.0 - v - w, v, w]
        }
    };
    let point = a * bary[0] + b * bary[1] + c * bary[2];
    ClosestPoint {
        bary,
        point,
        distance: (x - point).length(),
    }
}

/// Signed distance of a point to one triangle and its derivatives.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SignedDistance {
    /// Distance to the closest point, positive on the side the face normal points to.
    pub value: f64,
    /// `∂value/∂x`.
    pub d_point: DVec3,
    /// `∂value/∂p_k` for the three corners.
    pub d_corners: [DVec3; 3],
}

/// Signed distance of `x` to triangle `p`, outside = along `(p1-p0)×(p2-p0)`.
///
/// By the envelope theorem the closest point's barycentric coordinates are held fixed when
/// differentiating, so `∂r/∂x = s·û` and `∂r/∂p_k = -b_k s·û` with `û` the unit vector from the
/// closest point to `x` (the face normal when `x` lies on the face).
pub fn signed_distance(x: DVec3, p: [DVec3; 3]) -> SignedDistance {
    let cp = closest_point(x, p);
    let normal = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero();
    let diff = x - cp.point;
    let sign = if normal.dot(diff) < 0.0 { -1.0 } else { 1.0 };
    let dir = if cp.distance > 1e-12 {
        diff / cp.distance * sign
    } else {
        normal
    };
    SignedDistance {
        value: sign * cp.distance,
        d_point: dir,
        d_corners: cp.bary.map(|b| -dir * b),
    }
}
