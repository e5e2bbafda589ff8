//! MoSh's input from a C3D file and a marker layout: labels matched, held-out markers split
//! off, a frame range cut out, and the checks that make bad input an error instead of a panic.

use std::ops::Range;

use bodykit_c3d::Points;

use crate::energy::Placement;
use crate::markers::{match_points, MarkerLayout};
use crate::pipeline::MarkerData;
use crate::MoshError;

/// Fewest matched markers MoSh accepts.
pub const MIN_MATCHED: usize = 5;

/// What goes into the pipeline, plus what was left out and why.
#[derive(Clone, Debug, PartialEq)]
pub struct Input {
    /// Markers that drive the fit.
    pub fit: MarkerData,
    /// Held-out markers (only evaluated), if any were asked for.
    pub heldout: Option<MarkerData>,
    /// C3D labels not used, each as "label (reason)".
    pub ignored: Vec<String>,
    /// First frame of the range, relative to the file's first frame.
    pub first_frame: usize,
}

/// Parses `A:B` (either end optional) into a frame range of a `n`-frame file.
pub fn parse_frames(spec: &str, n: usize) -> Result<Range<usize>, MoshError> {
    let bad = || {
        MoshError::Input(format!(
            "frame range {spec}: expected A:B with 0 <= A < B <= {n}"
        ))
    };
    let (a, b) = spec.split_once(':').ok_or_else(bad)?;
    let a = if a.is_empty() {
        0
    } else {
        a.trim().parse().map_err(|_| bad())?
    };
    let b = if b.is_empty() {
        n
    } else {
        b.trim().parse().map_err(|_| bad())?
    };
    if a >= b || b > n {
        return Err(bad());
    }
    Ok(a..b)
}

/// Builds MoSh's input from C3D `points` and `layout` (named `layout_name` in messages).
pub fn from_points(
    points: &Points,
    layout: &MarkerLayout,
    layout_name: &str,
    holdout: &[String],
    frames: Range<usize>,
) -> Result<Input, MoshError> {
    let matched = match_points(layout, points);
    if matched.matched.len() < MIN_MATCHED {
        let mut seen: Vec<&str> = points.labels.iter().map(|s| s.as_str()).collect();
        seen.truncate(60);
        return Err(MoshError::TooFewMarkers {
            layout: layout_name.to_string(),
            layout_size: layout.len(),
            matched: matched.matched.len(),
            needed: MIN_MATCHED,
            seen: if seen.is_empty() {
                "none".into()
            } else {
                seen.join(", ")
            },
        });
    }
    for h in holdout {
        if !matched
            .matched
            .iter()
            .any(|(_, l)| l.eq_ignore_ascii_case(h))
        {
            return Err(MoshError::Input(format!(
                "held-out marker {h}: not a matched marker (matched: {})",
                matched
                    .matched
                    .iter()
                    .map(|(_, l)| l.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            )));
        }
    }
    if points.n_frames == 0 {
        return Err(MoshError::Input(
            "the capture has no frames: there is nothing to fit".into(),
        ));
    }
    if frames.end > points.n_frames || frames.is_empty() {
        return Err(MoshError::Input(format!(
            "frame range {}..{} is outside the file's {} frames",
            frames.start, frames.end, points.n_frames
        )));
    }
    let ignored = matched
        .ignored
        .iter()
        .map(|i| format!("{} ({})", i.label, i.reason))
        .collect();
    let collect = |keep: &dyn Fn(&str) -> bool| -> Result<Option<MarkerData>, MoshError> {
        let chosen: Vec<&(usize, String)> =
            matched.matched.iter().filter(|(_, l)| keep(l)).collect();
        if chosen.is_empty() {
            return Ok(None);
        }
        let labels: Vec<String> = chosen.iter().map(|(_, l)| l.clone()).collect();
        let placements = labels
            .iter()
            .map(|l| {
                let m = layout.marker(l).expect("matched labels are layout labels");
                Placement {
                    vertex: m.vertex,
                    distance: m.distance_from_skin,
                }
            })
            .collect();
        let mut xyz = Vec::with_capacity(frames.len() * chosen.len() * 3);
        for t in frames.clone() {
            let row = points.frame(t);
            for (c, _) in &chosen {
                xyz.extend_from_slice(&row[*c]);
            }
        }
        MarkerData::from_array(labels, placements, &xyz).map(Some)
    };
    let is_held = |l: &str| holdout.iter().any(|h| h.eq_ignore_ascii_case(l));
    let fit = collect(&|l| !is_held(l))?
        .ok_or_else(|| MoshError::Input("every matched marker is held out".into()))?;
    if fit.labels.len() < MIN_MATCHED {
        return Err(MoshError::Input(format!(
            "only {} markers remain for fitting after holding out {}; need at least {MIN_MATCHED}",
            fit.labels.len(),
            holdout.len()
        )));
    }
    Ok(Input {
        fit,
        heldout: collect(&is_held)?,
        ignored,
        first_frame: frames.start,
    })
}
