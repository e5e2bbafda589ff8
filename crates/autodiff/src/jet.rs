//! `Jet<N>`: a dual number with a fixed-size gradient (Ceres' `Jet<T, N>`).

/// A value `v` and its gradient `d` with respect to `N` seeded variables.
///
/// Evaluate any `S: Scalar` function with Jets to get exact first derivatives;
/// seed variable `i` with [`Jet::variable`].
#[derive(Clone, Copy, Debug)]
pub struct Jet<const N: usize> {
    /// Real part.
    pub v: f64,
    /// Derivatives ∂v/∂x_i.
    pub d: [f64; N],
}

impl<const N: usize> Jet<N> {
    /// A jet with explicit value and gradient.
    pub fn new(v: f64, d: [f64; N]) -> Self {
        Jet { v, d }
    }

    /// A constant: zero gradient.
    pub fn constant(v: f64) -> Self {
        Jet { v, d: [0.0; N] }
    }

    /// The `i`-th independent variable with value `v` (gradient = unit vector eᵢ).
    /// An `i >= N` gives a constant.
    pub fn variable(v: f64, i: usize) -> Self {
        let mut d = [0.0; N];
        if let Some(di) = d.get_mut(i) {
            *di = 1.0;
        }
        Jet { v, d }
    }

    /// Seeds all `N` variables at once: `vars(x)[i] = variable(x[i], i)`.
    pub fn vars(x: [f64; N]) -> [Self; N] {
        std::array::from_fn(|i| Jet::variable(x[i], i))
    }

    fn val(&self) -> f64 {
        self.v
    }

    fn chain1(self, f: f64, df: f64) -> Self {
        Jet {
            v: f,
            d: std::array::from_fn(|i| df * self.d[i]),
        }
    }

    fn chain2(self, o: Self, f: f64, da: f64, db: f64) -> Self {
        Jet {
            v: f,
            d: std::array::from_fn(|i| da * self.d[i] + db * o.d[i]),
        }
    }
}

crate::dual::impl_dual!([const N: usize] Jet<N>);

/// Dense Jacobian of `f` at `x` by one Jet evaluation: returns `(values, jacobian)`,
/// the Jacobian row-major with `values.len()` rows and `N` columns.
pub fn jet_jacobian<const N: usize, F>(f: F, x: [f64; N]) -> (Vec<f64>, Vec<f64>)
where
    F: FnOnce(&[Jet<N>; N]) -> Vec<Jet<N>>,
{
    let out = f(&Jet::vars(x));
    let values = out.iter().map(|j| j.v).collect();
    let jac = out.iter().flat_map(|j| j.d).collect();
    (values, jac)
}
