//! Robustness beyond the thesis: markers whose error stays far above the others (mislabelled
//! or moved) are flagged as suspect and down-weighted, and any single gross error in a frame
//! is softened by a Cauchy loss, so neither can drag the body.

use bodykit_autodiff::RobustLoss;
use glam::DVec3;

/// The per-frame Cauchy loss, scale 4 cm: errors well below it keep full weight.
pub const FRAME_LOSS: RobustLoss = RobustLoss::Cauchy { scale: 0.04 };

/// A marker is suspect when its median error exceeds this (metres)…
pub const SUSPECT_ABS: f64 = 0.03;

/// …and this multiple of the median over all markers.
pub const SUSPECT_REL: f64 = 3.0;

/// Data weight of a suspect marker.
pub const SUSPECT_WEIGHT: f64 = 0.2;

/// Per-frame data weights: the persistent weight of each marker times the [`FRAME_LOSS`] scale
/// of its predicted error (iteratively reweighted least squares).
pub fn frame_weights(
    persistent: &[f64],
    predicted: &[DVec3],
    observed: &[Option<DVec3>],
) -> Vec<f64> {
    persistent
        .iter()
        .zip(predicted.iter().zip(observed))
        .map(|(w, (p, o))| match o {
            Some(o) => w * FRAME_LOSS.scale(p.distance(*o)),
            None => *w,
        })
        .collect()
}

/// Median of the finite values, `None` when there are none.
pub fn median(values: &[f64]) -> Option<f64> {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    })
}

/// Which markers are suspect given each marker's errors over frames (metres).
pub fn suspects(errors_per_marker: &[Vec<f64>]) -> Vec<bool> {
    let medians: Vec<Option<f64>> = errors_per_marker.iter().map(|e| median(e)).collect();
    let typical = median(&medians.iter().flatten().copied().collect::<Vec<_>>()).unwrap_or(0.0);
    let limit = SUSPECT_ABS.max(SUSPECT_REL * typical);
    medians
        .iter()
        .map(|m| m.is_some_and(|m| m > limit))
        .collect()
}

/// Persistent data weights from [`suspects`].
pub fn persistent_weights(suspect: &[bool]) -> Vec<f64> {
    suspect
        .iter()
        .map(|&s| if s { SUSPECT_WEIGHT } else { 1.0 })
        .collect()
}
