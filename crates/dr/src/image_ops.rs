//! The linear operators the thesis applies to rendered images (Gaussian pyramid,
//! finite-difference edges, moments), each with its derivative.
//!
//! Every operator is linear, so it is a sparse matrix `M`: applied to a differentiable image
//! ([`Array`], e.g. a rendered [`crate::render::SceneNode`] minus an observed image) with
//! [`Array::sparse_matmul`] it gives `M x` with Jacobian `M J` (Fig 4-3, Fig 4-5).

use bodykit_autodiff::{sparse::Csr, Array};

use crate::DrError;

/// OpenCV's `BORDER_REFLECT_101` index into `0..n` (clamped when `n < 3`).
fn reflect101(i: isize, n: usize) -> usize {
    let n = n as isize;
    if n < 3 {
        return i.clamp(0, n - 1) as usize;
    }
    let r = if i < 0 {
        -i
    } else if i >= n {
        2 * n - 2 - i
    } else {
        i
    };
    r.clamp(0, n - 1) as usize
}

/// `cv2.pyrDown` as a matrix: 5×5 binomial blur `[1 4 6 4 1]/16` then every second pixel,
/// output `(w+1)/2 × (h+1)/2`. Returns the operator and the output size.
pub fn pyr_down(
    width: usize,
    height: usize,
    channels: usize,
) -> Result<(Csr, usize, usize), DrError> {
    const K: [f64; 5] = [1.0 / 16.0, 4.0 / 16.0, 6.0 / 16.0, 4.0 / 16.0, 1.0 / 16.0];
    let (w2, h2) = (width.div_ceil(2), height.div_ceil(2));
    let mut trip = Vec::with_capacity(w2 * h2 * channels * 25);
    for y in 0..h2 {
        for x in 0..w2 {
            for (dy, ky) in K.iter().enumerate() {
                let sy = reflect101(2 * y as isize + dy as isize - 2, height);
                for (dx, kx) in K.iter().enumerate() {
                    let sx = reflect101(2 * x as isize + dx as isize - 2, width);
                    for c in 0..channels {
                        trip.push((
                            (y * w2 + x) * channels + c,
                            (sy * width + sx) * channels + c,
                            ky * kx,
                        ));
                    }
                }
            }
        }
    }
    Ok((
        Csr::from_triplets(w2 * h2 * channels, width * height * channels, &trip)?,
        w2,
        h2,
    ))
}

/// How [`gaussian_pyramid`] weighs its levels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Normalization {
    /// Levels as they are: `½‖r‖²` is the sum of squared errors over all levels.
    Sse,
    /// Level `l` divided by `√(its length)`: each level contributes its mean squared error.
    Size,
}

/// Gaussian pyramid of a differentiable image `x` (`width × height × channels`, flattened):
/// levels `0 … n_levels−1` (level 0 is `x` itself, each further level one [`pyr_down`] of the
/// previous) concatenated, weighted per `normalization` — Fig 4-3's
/// `gaussian_pyramid(difference, n_levels, normalization)`. Chaining level by level keeps every
/// Jacobian product as sparse as one 5×5 blur.
pub fn gaussian_pyramid(
    x: &Array,
    (width, height, channels): (usize, usize, usize),
    n_levels: usize,
    normalization: Normalization,
) -> Result<Array, DrError> {
    if x.len() != width * height * channels || width == 0 || height == 0 || n_levels == 0 {
        return Err(DrError::invalid(
            "gaussian pyramid",
            format!(
                "{width}x{height}x{channels} image with {} values, {n_levels} levels",
                x.len()
            ),
        ));
    }
    let (mut cur, mut w, mut h) = (x.reshape(&[x.len()])?, width, height);
    let mut levels = Vec::with_capacity(n_levels);
    for level in 0..n_levels {
        if level > 0 {
            let (op, w2, h2) = pyr_down(w, h, channels)?;
            cur = Array::sparse_matmul(&op, &cur)?;
            (w, h) = (w2, h2);
        }
        levels.push(match normalization {
            Normalization::Sse => cur.clone(),
            Normalization::Size => cur.scale(1.0 / (cur.len() as f64).sqrt()),
        });
    }
    Ok(Array::concat(&levels.iter().collect::<Vec<_>>()))
}

/// Finite-difference edge images as one operator: horizontal `I(x+1, y) − I(x, y)`
/// (`(w−1) × h × c` rows) stacked on vertical `I(x, y+1) − I(x, y)` (`w × (h−1) × c` rows),
/// the edge filter of Fig 4-5.
pub fn edge_operator(width: usize, height: usize, channels: usize) -> Result<Csr, DrError> {
    let idx = |x: usize, y: usize, c: usize| (y * width + x) * channels + c;
    let mut trip = Vec::new();
    let mut row = 0;
    for (dx, dy) in [(1, 0), (0, 1)] {
        for y in 0..height - dy {
            for x in 0..width - dx {
                for c in 0..channels {
                    trip.push((row, idx(x + dx, y + dy, c), 1.0));
                    trip.push((row, idx(x, y, c), -1.0));
                    row += 1;
                }
            }
        }
    }
    Ok(Csr::from_triplets(row, width * height * channels, &trip)?)
}

/// Raw image moments `m_pq = Σ xᵖ yᑫ I(x, y, c)` for all `p + q ≤ order`, per channel, as an
/// operator (rows ordered by `(p, q)` with `p` outer, channel fastest; `x`, `y` in pixels).
pub fn moments_operator(
    width: usize,
    height: usize,
    channels: usize,
    order: u32,
) -> Result<Csr, DrError> {
    let pq: Vec<(i32, i32)> = (0..=order as i32)
        .flat_map(|p| (0..=order as i32 - p).map(move |q| (p, q)))
        .collect();
    let mut trip = Vec::with_capacity(pq.len() * width * height * channels);
    for (m, &(p, q)) in pq.iter().enumerate() {
        for y in 0..height {
            for x in 0..width {
                let w = (x as f64).powi(p) * (y as f64).powi(q);
                for c in 0..channels {
                    trip.push((m * channels + c, (y * width + x) * channels + c, w));
                }
            }
        }
    }
    Ok(Csr::from_triplets(
        pq.len() * channels,
        width * height * channels,
        &trip,
    )?)
}
