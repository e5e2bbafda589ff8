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
use crate::markerset_default::DISTANCE_FROM_SKIN;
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

/// Largest distance from the fitted skin accepted in each round of attaching, metres: each round
/// refits stage I with the markers attached so far, so a marker far from a body fitted with few
/// markers waits for a better fit of its segment before it is attached.
const ROUND_DISTANCE: [f64; 4] = [0.03, 0.03, 0.06, MAX_DISTANCE];

/// Most rounds of attaching: after [`ROUND_DISTANCE`]'s, rounds at its largest distance go on
/// while they attach markers, one segment further down a limb each (a shoulder study's arm).
const MAX_ROUNDS: usize = 8;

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
    let body = Body::new(model);
    let prior = PosePrior::for_joints(model.num_joints());
    let fit = |layout: &MarkerLayout| {
        let inp = input::from_points(points, layout, "layout", &[], frames.clone())?;
        Fitted::new(&body, &prior, &inp, options)
    };
    let candidates: Vec<(usize, String)> = (match_points(layout, points).ignored)
        .into_iter()
        .filter(|i| i.reason == IgnoreReason::NotInLayout)
        .map(|i| (i.index, i.label))
        .collect();
    let mut out = Extended {
        layout: layout.clone(),
        attached: Vec::new(),
        left_out: Vec::new(),
    };
    if candidates.is_empty() {
        return Ok(out);
    }
    // C3D index of each attached marker.
    let mut indices = Vec::new();
    for round in 0..MAX_ROUNDS {
        let max_distance = ROUND_DISTANCE[round.min(ROUND_DISTANCE.len() - 1)];
        let attached: Vec<usize> = indices.clone();
        let pending: Vec<&(usize, String)> = (candidates.iter())
            .filter(|(index, _)| !attached.contains(index))
            .collect();
        if pending.is_empty() {
            break;
        }
        let fitted = fit(&out.layout)?;
        let mut added = Vec::new();
        out.left_out.clear();
        for (index, label) in pending {
            match fitted.measure(points, frames.start, *index, max_distance) {
                Ok((vertex, distance)) => {
                    // Taken for a skin marker until measured again at the end, so that its
                    // segment is drawn to it rather than fitted off by the measured offset.
                    indices.push(*index);
                    let distance = distance.min(DISTANCE_FROM_SKIN);
                    added.push((strip_prefix(label).to_string(), vertex, distance))
                }
                Err(why) => out.left_out.push(format!("{label} ({why})")),
            }
        }
        if added.is_empty() && max_distance == MAX_DISTANCE {
            break;
        }
        add_markers(&mut out.layout, &added);
        out.attached.extend(added);
    }
    // A marker moving rigidly with one off the body is on the same object (a box held close).
    let off_body: Vec<usize> = (candidates.iter())
        .filter(|(index, _)| !indices.contains(index))
        .map(|(index, _)| *index)
        .collect();
    let mut k = 0;
    while k < indices.len() {
        let rigid_with =
            (off_body.iter()).find(|&&o| is_rigid(points, frames.clone(), indices[k], o));
        match rigid_with {
            Some(&o) => {
                out.attached.remove(k);
                out.left_out.push(format!(
                    "{} (moves rigidly with {}, which is off the body)",
                    points.labels[indices.remove(k)],
                    points.labels[o]
                ));
            }
            None => k += 1,
        }
    }
    // Measured again on the body fitted with every marker: the first measurement of each was
    // made on a body fitted with fewer, and took it for a skin marker.
    out.layout = layout.clone();
    add_markers(&mut out.layout, &out.attached);
    if !out.attached.is_empty() {
        let fitted = fit(&out.layout)?;
        for (a, &index) in out.attached.iter_mut().zip(&indices) {
            if let Ok((vertex, distance)) =
                fitted.measure(points, frames.start, index, MAX_DISTANCE)
            {
                (a.1, a.2) = (vertex, distance);
            }
        }
        out.layout = layout.clone();
        add_markers(&mut out.layout, &out.attached);
    }
    Ok(out)
}

/// The body stage I fits to a layout's markers: rest vertices and posed vertices per frame.
struct Fitted {
    /// Rest-pose vertices of the fitted shape.
    rest: Vec<DVec3>,
    /// Posed vertices of each of stage I's frames.
    posed: Vec<Vec<DVec3>>,
    /// Stage I's frames, relative to the input's first.
    frames: Vec<usize>,
}

impl Fitted {
    /// Runs stage I on `inp`.
    fn new(
        body: &Body,
        prior: &PosePrior,
        inp: &input::Input,
        options: &Stage1Options,
    ) -> Result<Fitted, MoshError> {
        let shape = stage1::fit_shape(body, &inp.fit.placements, &inp.fit.frames, prior, options)?;
        let all: Vec<u32> = (0..body.model.num_vertices() as u32).collect();
        let rest = (all.iter())
            .map(|&v| body.rest_vertex(&shape.betas, v))
            .collect();
        let posed = (shape.poses.iter().zip(&shape.trans))
            .map(|(pose, &trans)| {
                let at = BodyParams::new(shape.betas.clone(), pose.clone(), trans);
                Ok(body.posed(&at, &all, false)?.positions)
            })
            .collect::<Result<Vec<_>, MoshError>>()?;
        Ok(Fitted {
            rest,
            posed,
            frames: shape.frames,
        })
    }

    /// The attachment of C3D point `index` (frames counted from `first`) at most `max_distance`
    /// off the skin, or why it has none.
    fn measure(&self, points: &Points, first: usize, index: usize, max_distance: f64) -> Measured {
        let seen: Vec<(usize, DVec3)> = (self.frames.iter().enumerate())
            .filter_map(|(k, &t)| {
                let p = DVec3::from_array(points.get(first + t, index)?);
                p.is_finite().then_some((k, p))
            })
            .collect();
        measure(&self.rest, &self.posed, &seen, max_distance)
    }
}

/// The vertex and offset of a marker seen at `seen` (stage I frame, position): the medoid,
/// over frames, of its nearest posed vertices mapped to the rest pose, and the median distance.
fn measure(
    rest: &[DVec3],
    posed: &[Vec<DVec3>],
    seen: &[(usize, DVec3)],
    max_distance: f64,
) -> Measured {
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
    if distance > max_distance {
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

/// Largest standard deviation of the distance between two markers on one rigid object, metres.
pub const RIGID_STD: f64 = 0.003;

/// Whether points `a` and `b` keep their distance (within [`RIGID_STD`]) over `frames`, both
/// seen in at least [`MIN_SEEN`] of them.
fn is_rigid(points: &Points, frames: Range<usize>, a: usize, b: usize) -> bool {
    let d: Vec<f64> = frames
        .filter_map(|t| {
            let (p, q) = (points.get(t, a)?, points.get(t, b)?);
            let d = DVec3::from_array(p).distance(DVec3::from_array(q));
            d.is_finite().then_some(d)
        })
        .collect();
    if d.len() < MIN_SEEN {
        return false;
    }
    let mean = d.iter().sum::<f64>() / d.len() as f64;
    let var = d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / d.len() as f64;
    var.sqrt() < RIGID_STD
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
                    marker_radius: distance.min(DISTANCE_FROM_SKIN),
                    indices: [(label.clone(), *vertex)].into(),
                    extra,
                });
            }
        }
    }
}
