//! Robust losses ρ(s) of a squared residual-block norm s = ‖r_b‖², with ρ(s) ≈ s near 0.
//!
//! The robust cost is ½ Σ_b ρ(‖r_b‖²); iteratively reweighted least squares minimises it by
//! weighting block b by ρ′(s_b), that is scaling its residual by [`RobustLoss::scale`].

/// A robust loss function.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RobustLoss {
    /// ρ(s) = s: ordinary least squares.
    Trivial,
    /// Huber with threshold δ: s for √s ≤ δ, 2δ√s − δ² beyond (linear tails).
    Huber {
        /// Residual norm where the quadratic turns linear.
        delta: f64,
    },
    /// Geman–McClure with scale σ: σ² s / (σ² + s) (bounded, redescending).
    GemanMcClure {
        /// Residual norm at which the loss reaches half its asymptote σ².
        sigma: f64,
    },
    /// Cauchy with scale c: c² ln(1 + s/c²) (MoSh's per-frame marker loss).
    Cauchy {
        /// Residual norm at which the weight ρ′ has fallen to ½.
        scale: f64,
    },
    /// Smoothed L1 (pseudo-Huber): 2ε²(√(1 + s/ε²) − 1) ≈ 2ε√s for √s ≫ ε.
    L1 {
        /// Smoothing radius keeping the weight finite at zero.
        eps: f64,
    },
}

impl RobustLoss {
    /// ρ(s).
    pub fn rho(&self, s: f64) -> f64 {
        match *self {
            RobustLoss::Trivial => s,
            RobustLoss::Huber { delta } => {
                if s <= delta * delta {
                    s
                } else {
                    2.0 * delta * s.sqrt() - delta * delta
                }
            }
            RobustLoss::GemanMcClure { sigma } => {
                let s2 = sigma * sigma;
                s2 * s / (s2 + s)
            }
            RobustLoss::Cauchy { scale } => scale * scale * (s / (scale * scale)).ln_1p(),
            RobustLoss::L1 { eps } => 2.0 * eps * eps * ((1.0 + s / (eps * eps)).sqrt() - 1.0),
        }
    }

    /// ρ′(s), the IRLS weight of a block with squared norm s.
    pub fn weight(&self, s: f64) -> f64 {
        match *self {
            RobustLoss::Trivial => 1.0,
            RobustLoss::Huber { delta } => {
                if s <= delta * delta {
                    1.0
                } else {
                    delta / s.sqrt()
                }
            }
            RobustLoss::GemanMcClure { sigma } => {
                let s2 = sigma * sigma;
                (s2 / (s2 + s)).powi(2)
            }
            RobustLoss::Cauchy { scale } => 1.0 / (1.0 + s / (scale * scale)),
            RobustLoss::L1 { eps } => 1.0 / (1.0 + s / (eps * eps)).sqrt(),
        }
    }

    /// √ρ′(e²), the factor IRLS scales a block's residual by when its norm is `e`.
    pub fn scale(&self, e: f64) -> f64 {
        match *self {
            // Written from e/c rather than s = e², keeping MoSh's weights bit for bit.
            RobustLoss::Cauchy { scale } => 1.0 / (1.0 + (e / scale).powi(2)).sqrt(),
            _ => self.weight(e * e).sqrt(),
        }
    }

    /// Checks the parameter is positive and finite.
    pub fn validate(&self) -> Result<(), crate::AutodiffError> {
        let p = match *self {
            RobustLoss::Trivial => 1.0,
            RobustLoss::Huber { delta } => delta,
            RobustLoss::GemanMcClure { sigma } => sigma,
            RobustLoss::Cauchy { scale } => scale,
            RobustLoss::L1 { eps } => eps,
        };
        if p > 0.0 && p.is_finite() {
            Ok(())
        } else {
            Err(crate::AutodiffError::invalid(
                "RobustLoss",
                format!("parameter must be positive and finite, got {p}"),
            ))
        }
    }
}
