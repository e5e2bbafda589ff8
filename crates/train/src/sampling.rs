//! Random adult MakeHuman macro parameters, reproducible from a seed.

use crate::error::{Result, TrainError};
use crate::makehuman::{Factor, MacroParams};
use bodykit_autodiff::random::SplitMix64;

/// Closed ranges the sampler draws each macro variable from, uniformly; race is uniform on the simplex.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ranges {
    /// (min, max) of gender: 0 female, 1 male; a population is a narrow range at one end.
    pub gender: (f64, f64),
    /// (min, max) of age: 0 → 1 year, 0.5 → 25, 1 → 90 years.
    pub age: (f64, f64),
    /// (min, max) of muscle tone: 0 least, 1 most.
    pub muscle: (f64, f64),
    /// (min, max) of body weight: 0 least, 1 most.
    pub weight: (f64, f64),
    /// (min, max) of height: 0 shortest, 1 tallest.
    pub height: (f64, f64),
    /// (min, max) of proportions: 0 uncommon, 1 ideal.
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
                    gender: rng.range(self.gender.0, self.gender.1),
                    age: rng.range(self.age.0, self.age.1),
                    muscle: rng.range(self.muscle.0, self.muscle.1),
                    weight: rng.range(self.weight.0, self.weight.1),
                    height: rng.range(self.height.0, self.height.1),
                    proportions: rng.range(self.proportions.0, self.proportions.1),
                    race: e.map(|x| x / sum),
                }
            })
            .collect()
    }
}
