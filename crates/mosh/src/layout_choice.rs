//! Which layout a capture wears when none is given: every built-in set is placed on the model
//! (and, for a model file, the built-in moshpp layouts are loaded) and matched against the
//! capture's labels; the one matching the most physical markers wins, the smaller on a tie.
//! [`infer`] then attaches the capture's other markers to the body ([`attach::extend`]).

use std::ops::Range;

use bodykit_c3d::Points;
use bodykit_smpl::Model;

use crate::attach;
use crate::input::MIN_MATCHED;

use crate::markers::{
    match_points, strip_prefix, IgnoreReason, LabelMatch, MarkerLayout, BUILTIN_LAYOUTS,
};
use crate::markerset_catalog::SETS;
use crate::markerset_default;
use crate::stage1::Stage1Options;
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

/// A capture's layout inferred: the best built-in one, extended with its other markers.
#[derive(Clone, Debug)]
pub struct Inferred {
    /// Name of the built-in layout it starts from.
    pub name: String,
    /// The layout of the capture's markers, by the capture's labels (subject prefix stripped):
    /// those of the built-in layout it has, and the attached ones.
    pub layout: MarkerLayout,
    /// What was assumed, one line: the choice ([`Choice::summary`]) and the markers attached.
    pub summary: String,
    /// Labels attached, with vertex and offset.
    pub attached: Vec<(String, u32, f64)>,
    /// Physical markers left out, each as "label (why)".
    pub left_out: Vec<String>,
}

/// The layout of `points` (frames `frames`) on `model`: [`choose`], then [`attach::extend`] with
/// stage I `options`.
pub fn infer(
    model: &Model,
    points: &Points,
    file_layouts: bool,
    frames: Range<usize>,
    options: &Stage1Options,
) -> Result<Inferred, MoshError> {
    let choice = choose(model, points, file_layouts)?;
    if choice.matched.matched.len() < MIN_MATCHED {
        return Err(MoshError::Input(format!(
            "no built-in marker layout matches {MIN_MATCHED} of the capture's labels (best: {}); \
             a layout for a capture whose labels match none is not inferred yet: give one",
            choice.summary()
        )));
    }
    let ext = attach::extend(model, points, &choice.layout, frames, options)?;
    let mut summary = format!("no marker layout given: chose {}", choice.summary());
    if !ext.attached.is_empty() {
        let labels: Vec<&str> = ext.attached.iter().map(|a| a.0.as_str()).collect();
        summary += &format!(
            "; attached {} more to the body fitted with those: {}",
            labels.len(),
            labels.join(", ")
        );
    }
    if !ext.left_out.is_empty() {
        summary += &format!("; left out {}", ext.left_out.join(", "));
    }
    Ok(Inferred {
        name: choice.name,
        layout: in_capture_names(&ext.layout, points),
        summary,
        attached: ext.attached,
        left_out: ext.left_out,
    })
}

/// `layout` cut down to the markers `points` match, each renamed to its capture label without
/// the subject prefix, so that moshpp reads the capture with it as it is.
fn in_capture_names(layout: &MarkerLayout, points: &Points) -> MarkerLayout {
    let matched = match_points(layout, points).matched;
    let mut out = layout.clone();
    for set in &mut out.markersets {
        set.indices = (matched.iter())
            .filter_map(|(index, label)| {
                let vertex = set.indices.get(label)?;
                Some((strip_prefix(&points.labels[*index]).to_string(), *vertex))
            })
            .collect();
    }
    out.markersets.retain(|s| !s.indices.is_empty());
    out
}
