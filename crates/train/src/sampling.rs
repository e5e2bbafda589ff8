//! Random adult MakeHuman macro parameters, reproducible from a seed.

use crate::error::{Result, TrainError};
use crate::makehuman::{Factor, MacroParams};

/// SplitMix64: a tiny generator whose output is fixed by its definition, so a seed rebuilds the same
/// model whatever `rand` version is around (`rand::rngs::StdRng` documents no such guarantee).
pub struct SplitMix64(u64);

impl SplitMix64 {
    pub fn new(seed: u64) -> Self {
        SplitMix64(seed)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1) with 53 random bits.
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    fn range(&mut self, (lo, hi): (f64, f64)) -> f64 {
        lo + (hi - lo) * self.uniform()
    }
}

/// Closed ranges the sampler draws each macro variable from, uniformly; race is uniform on the simplex.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ranges {
    pub gender: (f64, f64),
    pub age: (f64, f64),
    pub muscle: (f64, f64),
    pub weight: (f64, f64),
    pub height: (f64, f64),
    pub proportions: (f64, f64),
}

impl Ranges {
    /// Realistic adults (FORMAT.md, "Realism"): age 25–90 years (0.5–1), height within [0.25, 0.75]
    /// (no 2.3 m women), everything else over its full range; `gender` picks the population.
    pub fn adult(gender: (f64, f64)) -> Ranges {
        Ranges {
            gender,
            age: (0.5, 1.0),
            muscle: (0.0, 1.0),
            weight: (0.0, 1.0),
            height: (0.25, 0.75),
            proportions: (0.0, 1.0),
        }
    }

    /// Female population: gender variable within [0, 0.15].
    pub fn female() -> Ranges {
        Ranges::adult((0.0, 0.15))
    }

    /// Male population: gender variable within [0.85, 1].
    pub fn male() -> Ranges {
        Ranges::adult((0.85, 1.0))
    }

    /// Checks every range lies within [0, 1] and is not reversed.
    pub fn validate(&self) -> Result<()> {
        let all = [
            ("ranges.gender", self.gender),
            ("ranges.age", self.age),
            ("ranges.muscle", self.muscle),
            ("ranges.weight", self.weight),
            ("ranges.height", self.height),
            ("ranges.proportions", self.proportions),
        ];
        for (name, (lo, hi)) in all {
            if !(0.0..=1.0).contains(&lo) || !(0.0..=1.0).contains(&hi) || lo > hi {
                return Err(TrainError::setting(
                    name,
                    format!("[{lo}, {hi}] is not an interval within [0, 1]"),
                ));
            }
        }
        Ok(())
    }

    /// Whether a target with these factors can get a non-zero weight from parameters in these ranges
    /// (only the age factors depend on a range here: adults never weight baby or child targets).
    pub fn can_weight(&self, factors: &[Factor]) -> bool {
        let young_only = self.age.0 >= 0.5;
        !(young_only
            && factors
                .iter()
                .any(|f| matches!(f, Factor::Baby | Factor::Child)))
    }

    /// Draws `n` parameter sets.
    pub fn sample(&self, n: usize, rng: &mut SplitMix64) -> Vec<MacroParams> {
        (0..n)
            .map(|_| {
                let e = [(); 3].map(|_| -(1.0 - rng.uniform()).ln());
                let sum: f64 = e.iter().sum();
                MacroParams {
                    gender: rng.range(self.gender),
                    age: rng.range(self.age),
                    muscle: rng.range(self.muscle),
                    weight: rng.range(self.weight),
                    height: rng.range(self.height),
                    proportions: rng.range(self.proportions),
                    race: e.map(|x| x / sum),
                }
            })
            .collect()
    }
}
