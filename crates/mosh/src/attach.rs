//! Markers a layout lacks, attached to the body fitted with the markers it has: stage I is run
//! on the matched markers, and each other marker's nearest skin vertex and offset are measured
//! over stage I's frames. A marker far from the fitted skin, or one that slides over it (a box, a
//! wand, a force-plate marker, a segment the matched markers leave unfitted), is left out with
//! the reason. Attached markers join the layout and are refined in stage I like the others.

use std::ops::Range;

use bodykit_c3d::Points;
use bodykit_smpl::{BodyParams, Model};
use glam::DVec3;

use crate::body::Body;
use crate::input;
use crate::markers::{
    match_points, strip_prefix, IgnoreReason, MarkerLayout, MarkerSet, MAX_MARKER_OFFSET,
};
use crate::prior::PosePrior;
use crate::stage1::{self, Stage1Options};
use crate::MoshError;

/// Largest median distance from the fitted skin of an attached marker, metres ([`MAX_MARKER_OFFSET`]):
/// markers on plates and short wands are within it.
pub const MAX_DISTANCE: f64 = MAX_MARKER_OFFSET;

/// Largest median movement over the rest-pose skin of an attached marker across frames, metres.
pub const MAX_SPREAD: f64 = 0.04;

/// Fewest of stage I's frames a marker must be seen in to be attached.
pub const MIN_SEEN: usize = 3;

/// Rounds of attaching: each refits stage I with the markers attached so far.
const ROUNDS: usize = 4;

/// The `type` of the markerset holding markers attached here.
pub const ATTACHED_TYPE: &str = "attached";

/// A layout extended with attached markers, and the markers left out.
#[derive(Clone, Debug)]
pub struct Extended {
    /// The layout with the attached markers.
    pub layout: MarkerLayout,
    /// Labels attached, with vertex and offset.
    pub attached: Vec<(String, u32, f64)>,
    /// Labels left out, each as "label (why)", the label as the capture writes it.
    pub left_out: Vec<String>,
}

/// A marker's measured attachment, or why it has none.
type Measured = Result<(u32, f64), String>;

/// Attaches the capture's physical markers that `layout` lacks (frames `frames` of `points`)
/// to the body `model` fitted with the markers it has.
pub fn extend(
    model: &Model,
    points: &Points,
    layout: &MarkerLayout,
    frames: Range<usize>,
    options: &Stage1Options,
) -> Result<Extended, MoshError> {
    let mut out = Extended {
        layout: layout.clone(),
        attached: Vec::new(),
        left_out: Vec::new(),
    };
    let body = Body::new(model);
    let prior = PosePrior::for_joints(model.num_joints());
    for round in 0..ROUNDS {
        let unmatched: Vec<(usize, String)> = (match_points(&out.layout, points).ignored)
            .into_iter()
            .filter(|i| i.reason == IgnoreReason::NotInLayout)
            .map(|i| (i.index, i.label))
            .collect();
        if unmatched.is_empty() {
            break;
        }
        let inp = input::from_points(points, &out.layout, "layout", &[], frames.clone())?;
        let shape =
            stage1::fit_shape(&body, &inp.fit.placements, &inp.fit.frames, &prior, options)?;
        let all: Vec<u32> = (0..model.num_vertices() as u32).collect();
        let rest: Vec<DVec3> = all
            .iter()
            .map(|&v| body.rest_vertex(&shape.betas, v))
            .collect();
        let posed = (shape.poses.iter().zip(&shape.trans))
            .map(|(pose, &trans)| {
                let at = BodyParams::new(shape.betas.clone(), pose.clone(), trans);
                Ok(body.posed(&at, &all, false)?.positions)
            })
            .collect::<Result<Vec<_>, MoshError>>()?;
        let mut added = Vec::new();
        out.left_out.clear();
        for (index, label) in &unmatched {
            let seen: Vec<(usize, DVec3)> = (shape.frames.iter().enumerate())
                .filter_map(|(k, &t)| {
                    let p = points.get(frames.start + t, *index)?;
                    let p = DVec3::from_array(p);
                    p.is_finite().then_some((k, p))
                })
                .collect();
            match measure(&rest, &posed, &seen) {
                Ok((vertex, distance)) => {
                    added.push((strip_prefix(label).to_string(), vertex, distance))
                }
                Err(why) if round + 1 == ROUNDS => out.left_out.push(format!("{label} ({why})")),
                Err(_) => {}
            }
        }
        if added.is_empty() {
            break;
        }
        add_markers(&mut out.layout, &added);
        out.attached.extend(added);
    }
    Ok(out)
}

/// The vertex and offset of a marker seen at `seen` (stage I frame, position): the medoid,
/// over frames, of its nearest posed vertices mapped to the rest pose, and the median distance.
fn measure(rest: &[DVec3], posed: &[Vec<DVec3>], seen: &[(usize, DVec3)]) -> Measured {
    if seen.len() < MIN_SEEN {
        return Err(format!(
            "seen in {} of stage I's frames, fewer than {MIN_SEEN}",
            seen.len()
        ));
    }
    let nearest: Vec<(u32, f64)> = seen
        .iter()
        .map(|&(k, p)| {
            let (v, d) = (posed[k].iter().enumerate())
                .map(|(v, q)| (v, q.distance_squared(p)))
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .expect("a model has vertices");
            (v as u32, d.sqrt())
        })
        .collect();
    let distance = median(nearest.iter().map(|n| n.1).collect());
    if distance > MAX_DISTANCE {
        return Err(format!(
            "not on the body: {:.0} cm from the fitted skin",
            distance * 100.0
        ));
    }
    let at = |i: usize| rest[nearest[i].0 as usize];
    let spread_from =
        |i: usize| median((0..nearest.len()).map(|j| at(i).distance(at(j))).collect());
    let (medoid, spread) = (0..nearest.len())
        .map(|i| (i, spread_from(i)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .expect("seen is not empty");
    if spread > MAX_SPREAD {
        return Err(format!(
            "moves over the fitted skin by {:.0} cm: on no body segment, or on one the matched \
             markers do not fit",
            spread * 100.0
        ));
    }
    Ok((nearest[medoid].0, distance))
}

/// The median of `values` (not empty).
fn median(mut values: Vec<f64>) -> f64 {
    values.sort_by(f64::total_cmp);
    values[values.len() / 2]
}

/// Adds `markers` (label, vertex, offset) to `layout`, one markerset per offset rounded to the
/// millimetre, as moshpp gives each set one offset.
fn add_markers(layout: &mut MarkerLayout, markers: &[(String, u32, f64)]) {
    for (label, vertex, distance) in markers {
        let distance = (distance * 1000.0).round() / 1000.0;
        let set = layout.markersets.iter_mut().find(|s| {
            s.extra.get("type").and_then(|t| t.as_str()) == Some(ATTACHED_TYPE)
                && s.distance_from_skin == distance
        });
        match set {
            Some(set) => {
                set.indices.insert(label.clone(), *vertex);
            }
            None => {
                let mut extra = serde_json::Map::new();
                extra.insert("type".into(), ATTACHED_TYPE.into());
                layout.markersets.push(MarkerSet {
                    distance_from_skin: distance,
                    marker_radius: distance.min(crate::markerset_default::DISTANCE_FROM_SKIN),
                    indices: [(label.clone(), *vertex)].into(),
                    extra,
                });
            }
        }
    }
}
