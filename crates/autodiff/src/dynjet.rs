//! `DynJet`: a dual number whose gradient width is chosen at run time.
//!
//! To stay `Copy` (so generic `Scalar` code works unchanged), a `DynJet` holds only its
//! value and a handle; gradients live in a thread-local bump arena that exists for the
//! duration of one [`DynJet::scope`] call. Constants never touch the arena.

use std::cell::{Cell, RefCell};

const CONST_SLOT: u32 = u32::MAX;

#[derive(Default)]
struct Arena {
    width: usize,
    generation: u32,
    data: Vec<f64>,
}

thread_local! {
    static ARENA: RefCell<Arena> = RefCell::new(Arena::default());
    static NEXT_GENERATION: Cell<u32> = const { Cell::new(1) };
}

/// A value plus a run-time-width gradient stored in the current [`DynJet::scope`].
///
/// Using a `DynJet` outside the scope that created it is a programming error and panics.
#[derive(Clone, Copy, Debug)]
pub struct DynJet {
    v: f64,
    slot: u32,
    generation: u32,
}

impl DynJet {
    /// A constant (zero gradient); valid in any scope.
    pub fn constant(v: f64) -> Self {
        DynJet {
            v,
            slot: CONST_SLOT,
            generation: 0,
        }
    }

    /// Runs `f` with one seeded variable per entry of `x` (gradient width `x.len()`).
    /// Scopes nest; each has its own arena, freed when `f` returns.
    pub fn scope<R>(x: &[f64], f: impl FnOnce(&[DynJet]) -> R) -> R {
        let n = x.len();
        let generation = NEXT_GENERATION.with(|g| {
            let id = g.get();
            g.set(id.wrapping_add(1).max(1));
            id
        });
        let saved = ARENA.with(|a| {
            let mut a = a.borrow_mut();
            let fresh = Arena {
                width: n,
                generation,
                data: Vec::with_capacity(n * n * 4),
            };
            std::mem::replace(&mut *a, fresh)
        });
        let vars: Vec<DynJet> = ARENA.with(|a| {
            let mut a = a.borrow_mut();
            (0..n)
                .map(|i| {
                    let slot = a.data.len();
                    a.data.resize(slot + n, 0.0);
                    a.data[slot + i] = 1.0;
                    DynJet {
                        v: x[i],
                        slot: (slot / n.max(1)) as u32,
                        generation,
                    }
                })
                .collect()
        });
        let out = f(&vars);
        ARENA.with(|a| *a.borrow_mut() = saved);
        out
    }

    /// Dense Jacobian of `f` at `x`: `(values, jacobian)` with the Jacobian row-major,
    /// `values.len()` rows by `x.len()` columns.
    pub fn jacobian(x: &[f64], f: impl FnOnce(&[DynJet]) -> Vec<DynJet>) -> (Vec<f64>, Vec<f64>) {
        Self::scope(x, |vars| {
            let out = f(vars);
            let values = out.iter().map(|j| j.v).collect();
            let jac = out.iter().flat_map(|j| j.gradient()).collect();
            (values, jac)
        })
    }

    /// The gradient with respect to the variables of the current scope.
    pub fn gradient(&self) -> Vec<f64> {
        ARENA.with(|a| {
            let a = a.borrow();
            if self.slot == CONST_SLOT {
                return vec![0.0; a.width];
            }
            self.check(&a);
            let s = self.slot as usize * a.width;
            a.data[s..s + a.width].to_vec()
        })
    }

    fn check(&self, a: &Arena) {
        assert!(
            self.generation == a.generation,
            "DynJet used outside the DynJet::scope that created it"
        );
    }

    fn val(&self) -> f64 {
        self.v
    }

    fn chain1(self, f: f64, df: f64) -> Self {
        if self.slot == CONST_SLOT {
            return DynJet::constant(f);
        }
        ARENA.with(|a| {
            let mut a = a.borrow_mut();
            self.check(&a);
            let w = a.width;
            let src = self.slot as usize * w;
            let dst = a.data.len();
            a.data.reserve(w);
            for k in 0..w {
                let g = df * a.data[src + k];
                a.data.push(g);
            }
            DynJet {
                v: f,
                slot: (dst / w) as u32,
                generation: self.generation,
            }
        })
    }

    fn chain2(self, o: Self, f: f64, da: f64, db: f64) -> Self {
        match (self.slot == CONST_SLOT, o.slot == CONST_SLOT) {
            (true, true) => return DynJet::constant(f),
            (false, true) => return self.chain1(f, da),
            (true, false) => return o.chain1(f, db),
            (false, false) => {}
        }
        ARENA.with(|a| {
            let mut a = a.borrow_mut();
            self.check(&a);
            o.check(&a);
            let w = a.width;
            let (sa, sb) = (self.slot as usize * w, o.slot as usize * w);
            let dst = a.data.len();
            a.data.reserve(w);
            for k in 0..w {
                let g = da * a.data[sa + k] + db * a.data[sb + k];
                a.data.push(g);
            }
            DynJet {
                v: f,
                slot: (dst / w) as u32,
                generation: self.generation,
            }
        })
    }
}

crate::dual::impl_dual!([] DynJet);
