//! MakeHuman macro parameters and how they weight the macro targets (FORMAT.md, "Macro targets").

use super::Target;
use crate::error::{Result, TrainError};
use rayon::prelude::*;
use std::ops::ControlFlow;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

/// One factor a macro target's file name names; a target's weight is the product of its factors.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Factor {
    /// `african`: weight `race[0]`.
    African,
    /// `asian`: weight `race[1]`.
    Asian,
    /// `caucasian`: weight `race[2]`.
    Caucasian,
    /// `female`: weight 1 − gender.
    Female,
    /// `male`: weight gender.
    Male,
    /// `baby`: weight max(0, 1 − 5.333·age) below age 0.5, else 0.
    Baby,
    /// `child`: weight max(0, min(1, 5.333·age) − young) below age 0.5, else 0.
    Child,
    /// `young`: weight max(0, 3.2·(age − 0.1875)) below age 0.5, 1 − old above.
    Young,
    /// `old`: weight 2·age − 1 from age 0.5, else 0.
    Old,
    /// `minmuscle`: weight max(0, 1 − 2·muscle).
    MinMuscle,
    /// `averagemuscle`: weight 1 − minmuscle − maxmuscle.
    AverageMuscle,
    /// `maxmuscle`: weight max(0, 2·muscle − 1).
    MaxMuscle,
    /// `minweight`: weight max(0, 1 − 2·weight).
    MinWeight,
    /// `averageweight`: weight 1 − minweight − maxweight.
    AverageWeight,
    /// `maxweight`: weight max(0, 2·weight − 1).
    MaxWeight,
    /// `minheight`: weight max(0, 1 − 2·height).
    MinHeight,
    /// `maxheight`: weight max(0, 2·height − 1).
    MaxHeight,
    /// `uncommonproportions`: weight max(0, 1 − 2·proportions).
    UncommonProportions,
    /// `idealproportions`: weight max(0, 2·proportions − 1).
    IdealProportions,
}

impl Factor {
    /// The factor a file-name token stands for; `universal` stands for none (`Ok(None)`).
    fn from_token(token: &str) -> std::result::Result<Option<Factor>, ()> {
        use Factor::*;
        Ok(Some(match token {
            "universal" => return Ok(None),
            "african" => African,
            "asian" => Asian,
            "caucasian" => Caucasian,
            "female" => Female,
            "male" => Male,
            "baby" => Baby,
            "child" => Child,
            "young" => Young,
            "old" => Old,
            "minmuscle" => MinMuscle,
            "averagemuscle" => AverageMuscle,
            "maxmuscle" => MaxMuscle,
            "minweight" => MinWeight,
            "averageweight" => AverageWeight,
            "maxweight" => MaxWeight,
            "minheight" => MinHeight,
            "maxheight" => MaxHeight,
            "uncommonproportions" => UncommonProportions,
            "idealproportions" => IdealProportions,
            _ => return Err(()),
        }))
    }
}

/// MakeHuman's macro variables, each in [0, 1]; `race` = (african, asian, caucasian) sums to 1.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MacroParams {
    /// 0 female, 1 male.
    pub gender: f64,
    /// 0 → 1 year, 0.1875 → 11, 0.5 → 25, 1 → 90 years.
    pub age: f64,
    /// Muscle tone: 0 least, 0.5 average, 1 most.
    pub muscle: f64,
    /// Body weight: 0 least, 0.5 average, 1 most.
    pub weight: f64,
    /// 0 shortest, 1 tallest (for a woman 1.22 m and 2.31 m).
    pub height: f64,
    /// 0 uncommon, 1 ideal proportions (0.5: neither target).
    pub proportions: f64,
    /// (african, asian, caucasian) fractions, summing to 1.
    pub race: [f64; 3],
}

impl Default for MacroParams {
    /// MakeHuman's default human: all variables 0.5, races 1/3 each.
    fn default() -> Self {
        MacroParams {
            gender: 0.5,
            age: 0.5,
            muscle: 0.5,
            weight: 0.5,
            height: 0.5,
            proportions: 0.5,
            race: [1.0 / 3.0; 3],
        }
    }
}

/// (min, average, max) weights of a three-level variable (muscle, weight).
fn three_level(x: f64) -> [f64; 3] {
    let min = (1.0 - 2.0 * x).max(0.0);
    let max = (2.0 * x - 1.0).max(0.0);
    [min, 1.0 - min - max, max]
}

/// (baby, child, young, old) weights of the age variable.
fn age_levels(a: f64) -> [f64; 4] {
    if a < 0.5 {
        let young = (3.2 * (a - 0.1875)).max(0.0);
        let baby = (1.0 - 5.333 * a).max(0.0);
        let child = ((5.333 * a).min(1.0) - young).max(0.0);
        [baby, child, young, 0.0]
    } else {
        let old = 2.0 * a - 1.0;
        [0.0, 0.0, 1.0 - old, old]
    }
}

impl MacroParams {
    /// The weight of one factor at these parameters.
    pub fn factor(&self, f: Factor) -> f64 {
        use Factor::*;
        match f {
            African => self.race[0],
            Asian => self.race[1],
            Caucasian => self.race[2],
            Female => 1.0 - self.gender,
            Male => self.gender,
            Baby => age_levels(self.age)[0],
            Child => age_levels(self.age)[1],
            Young => age_levels(self.age)[2],
            Old => age_levels(self.age)[3],
            MinMuscle => three_level(self.muscle)[0],
            AverageMuscle => three_level(self.muscle)[1],
            MaxMuscle => three_level(self.muscle)[2],
            MinWeight => three_level(self.weight)[0],
            AverageWeight => three_level(self.weight)[1],
            MaxWeight => three_level(self.weight)[2],
            MinHeight => (1.0 - 2.0 * self.height).max(0.0),
            MaxHeight => (2.0 * self.height - 1.0).max(0.0),
            UncommonProportions => (1.0 - 2.0 * self.proportions).max(0.0),
            IdealProportions => (2.0 * self.proportions - 1.0).max(0.0),
        }
    }
}

/// A macro target with the factors its file name names.
pub struct MacroTarget {
    /// Path relative to `targets/macrodetails/`, e.g. `height/female-young-…-maxheight.target.gz`.
    pub name: String,
    /// The factors its file name names (`universal` names none); its weight is their product.
    pub factors: Vec<Factor>,
    /// Its sparse vertex offsets.
    pub target: Target,
}

impl MacroTarget {
    /// The target's weight: the product of its factors' weights.
    pub fn weight(&self, p: &MacroParams) -> f64 {
        self.factors.iter().map(|&f| p.factor(f)).product()
    }
}

/// The factors named by a target file name such as `caucasian-female-young.target.gz`.
pub fn parse_factors(path: &Path) -> Result<Vec<Factor>> {
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
    let stem = name
        .strip_suffix(".target.gz")
        .ok_or_else(|| TrainError::malformed(path, None, "file name does not end in .target.gz"))?;
    let mut factors = Vec::new();
    for token in stem.split('-') {
        match Factor::from_token(token) {
            Ok(Some(f)) => factors.push(f),
            Ok(None) => {}
            Err(()) => {
                return Err(TrainError::malformed(
                    path,
                    None,
                    format!("unknown macro factor {token:?} in file name"),
                ))
            }
        }
    }
    Ok(factors)
}

/// Loads the targets in `dir` (= `targets/macrodetails`), `dir/height` and `dir/proportions` whose
/// factors pass `keep`, in sorted file-name order, decoding them in parallel.
pub(super) fn load_targets(
    dir: &Path,
    num_vertices: usize,
    keep: impl Fn(&[Factor]) -> bool,
    progress: &(dyn Fn(usize, usize) -> ControlFlow<()> + Sync),
) -> Result<Vec<MacroTarget>> {
    let mut wanted = Vec::new();
    for sub in ["", "height", "proportions"] {
        let folder = dir.join(sub);
        let entries = std::fs::read_dir(&folder).map_err(|source| TrainError::Io {
            path: folder.clone(),
            source,
        })?;
        let mut names: Vec<String> = entries
            .filter_map(|e| e.ok()?.file_name().into_string().ok())
            .filter(|n| n.ends_with(".target.gz"))
            .collect();
        names.sort();
        for n in names {
            let path = folder.join(&n);
            let factors = parse_factors(&path)?;
            if keep(&factors) {
                let name = if sub.is_empty() {
                    n
                } else {
                    format!("{sub}/{n}")
                };
                wanted.push((name, path, factors));
            }
        }
    }
    if wanted.is_empty() {
        return Err(TrainError::malformed(dir, None, "no macro targets found"));
    }
    let (total, done) = (wanted.len(), AtomicUsize::new(0));
    wanted
        .into_par_iter()
        .map(|(name, path, factors)| {
            let target = Target::parse(&path, num_vertices)?;
            if progress(done.fetch_add(1, Ordering::Relaxed) + 1, total).is_break() {
                return Err(TrainError::Interrupted);
            }
            Ok(MacroTarget {
                name,
                factors,
                target,
            })
        })
        .collect()
}
