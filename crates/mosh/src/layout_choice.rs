//! Which layout a capture wears when none is given: every built-in set is placed on the model
//! (and, for a model file, the built-in moshpp layouts are loaded) and matched against the
//! capture's labels; the one matching the most physical markers wins, the smaller on a tie.

use bodykit_c3d::Points;
use bodykit_smpl::Model;

use crate::markers::{match_points, IgnoreReason, LabelMatch, MarkerLayout, BUILTIN_LAYOUTS};
use crate::markerset_catalog::SETS;
use crate::markerset_default;
use crate::MoshError;

/// The layout chosen for a capture and how well it matched.
#[derive(Clone, Debug)]
pub struct Choice {
    /// The layout's built-in name.
    pub name: String,
    /// The layout, on the model it was chosen for.
    pub layout: MarkerLayout,
    /// How the capture's points match it.
    pub matched: LabelMatch,
    /// The capture's physical markers: points neither unlabelled nor computed.
    pub physical: usize,
    /// Every candidate's name and matched count, best first.
    pub ranking: Vec<(String, usize)>,
}

impl Choice {
    /// One line for the log and the report: what was chosen and why.
    pub fn summary(&self) -> String {
        let others: Vec<String> = (self.ranking.iter().skip(1).take(3))
            .map(|(n, c)| format!("{n} {c}"))
            .collect();
        format!(
            "{}: {} of the capture's {} physical markers matched by name (runners-up: {})",
            self.name,
            self.matched.matched.len(),
            self.physical,
            if others.is_empty() {
                "none".to_string()
            } else {
                others.join(", ")
            }
        )
    }
}

/// The built-in layout of `model` matching the most of `points`' labels. The built-in moshpp
/// layouts join the candidates when `file_layouts` (models other than the default one, whose
/// vertex ids they are written for); those with vertex ids beyond the model are skipped.
pub fn choose(model: &Model, points: &Points, file_layouts: bool) -> Result<Choice, MoshError> {
    let mut candidates: Vec<(String, MarkerLayout)> = Vec::new();
    if file_layouts {
        for (name, _) in BUILTIN_LAYOUTS {
            let layout = markerset_default::layout_file(name)?;
            if layout.check_vertices(model.num_vertices()).is_ok() {
                candidates.push((name.to_string(), layout));
            }
        }
    }
    if model.num_joints() == 24 {
        for set in SETS {
            candidates.push((
                set.name.to_string(),
                markerset_default::place_set(model, set)?,
            ));
        }
    }
    let mut scored: Vec<(String, MarkerLayout, LabelMatch)> = candidates
        .into_iter()
        .map(|(name, layout)| {
            let m = match_points(&layout, points);
            (name, layout, m)
        })
        .collect();
    // Stable: on equal counts and sizes the earlier candidate stays first.
    scored.sort_by_key(|(_, layout, m)| (std::cmp::Reverse(m.matched.len()), layout.len()));
    let ranking = scored
        .iter()
        .map(|(n, _, m)| (n.clone(), m.matched.len()))
        .collect();
    let (name, layout, matched) = scored.into_iter().next().ok_or_else(|| {
        MoshError::Input(format!(
            "{}: no built-in marker layout fits a model with {} joints",
            model.source,
            model.num_joints()
        ))
    })?;
    let physical = matched.matched.len()
        + (matched.ignored.iter())
            .filter(|i| {
                matches!(
                    i.reason,
                    IgnoreReason::NotInLayout | IgnoreReason::Duplicate { .. }
                )
            })
            .count();
    Ok(Choice {
        name,
        layout,
        matched,
        physical,
        ranking,
    })
}
