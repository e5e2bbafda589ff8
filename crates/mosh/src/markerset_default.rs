//! Anatomical landmarks on the default model, placed from the standard Vicon/CMU/ISB placement
//! descriptions, and the built-in sets of [`crate::markerset_catalog`] placed from them: each
//! landmark is where a ray from an anatomical anchor (a joint of the rest-pose skeleton, offset)
//! in a prescribed direction first leaves the skin, e.g. LKNE on the lateral side of the left
//! knee joint, LHEE behind the ankle, C7 at the back of the neck base.
//!
//! The landmarks are named after the CMU marker on the site where there is one (`LFWT` for the
//! anterior superior iliac spine), else after the site (`SACR`, `LFAX`, `LTC1`).
//! [`place_named`] places any built-in set on a model with the SMPL-24 joint tree.

use glam::DVec3;

use bodykit_smpl::{joints, Model};

use crate::markers::{MarkerLayout, MarkerSet};
use crate::markerset_catalog::{self, SetSpec, CLUSTER_DISTANCE};
use crate::MoshError;

/// Name of the built-in CMU 41-marker layout.
pub const NAME: &str = "cmu41";

/// Name of the built-in 67-marker layout.
pub const NAME_67: &str = "ext67";

/// Distance of a 14 mm CMU marker's centre from the skin (base plus radius), metres.
pub const DISTANCE_FROM_SKIN: f64 = 0.0095;

/// Where along a segment the anchor sits: `from + t (to - from) + offset`.
#[derive(Clone, Copy, Debug)]
struct Anchor {
    from: usize,
    to: usize,
    t: f64,
    offset: DVec3,
}

/// One marker: label of its left (or midline) version, anchor, ray direction (made
/// perpendicular to the limb segment `limb` when given, so arm markers hold in a T- or A-pose
/// rest), whether it is mirrored to the right side (`L…` → `R…`).
struct Definition {
    label: &'static str,
    anchor: Anchor,
    dir: DVec3,
    limb: Option<(usize, usize)>,
    mirrored: bool,
}

const fn at(j: usize, offset: DVec3) -> Anchor {
    Anchor {
        from: j,
        to: j,
        t: 0.0,
        offset,
    }
}

const fn along(from: usize, to: usize, t: f64) -> Anchor {
    between(from, to, t, DVec3::ZERO)
}

const fn between(from: usize, to: usize, t: f64, offset: DVec3) -> Anchor {
    Anchor {
        from,
        to,
        t,
        offset,
    }
}

const fn def(label: &'static str, anchor: Anchor, dir: DVec3, mirrored: bool) -> Definition {
    Definition {
        label,
        anchor,
        dir,
        limb: None,
        mirrored,
    }
}

const fn arm(label: &'static str, anchor: Anchor, dir: DVec3, limb: (usize, usize)) -> Definition {
    Definition {
        label,
        anchor,
        dir,
        limb: Some(limb),
        mirrored: true,
    }
}

/// The CMU 41 sites (T-pose rest frame: y up, +z front, +x the body's left).
const DEFINITIONS: &[Definition] = {
    use joints::*;
    &[
        // A head band sits high on the forehead and low on the back of the head.
        def(
            "LFHD",
            at(HEAD, DVec3::new(0.0, 0.07, 0.0)),
            DVec3::new(0.45, 0.1, 1.0),
            true,
        ),
        def(
            "LBHD",
            at(HEAD, DVec3::new(0.0, 0.0, 0.0)),
            DVec3::new(0.45, 0.1, -1.0),
            true,
        ),
        def(
            "C7",
            at(NECK, DVec3::new(0.0, 0.0, 0.0)),
            DVec3::new(0.0, 0.25, -1.0),
            false,
        ),
        // The trunk markers are placed between the neck and spine3 joints, which sit far apart
        // in the default skeleton: the sternum and T10 about 60 % of the way down.
        def(
            "T10",
            along(NECK, SPINE3, 0.6),
            DVec3::new(0.0, 0.0, -1.0),
            false,
        ),
        def(
            "CLAV",
            at(NECK, DVec3::new(0.0, -0.04, 0.0)),
            DVec3::new(0.0, 0.0, 1.0),
            false,
        ),
        def(
            "STRN",
            along(NECK, SPINE3, 0.6),
            DVec3::new(0.0, 0.0, 1.0),
            false,
        ),
        def(
            "RBAC",
            between(NECK, SPINE3, 0.33, DVec3::new(-0.1, 0.0, 0.0)),
            DVec3::new(0.0, 0.0, -1.0),
            false,
        ),
        def(
            "LSHO",
            at(LEFT_SHOULDER, DVec3::new(-0.01, 0.0, 0.0)),
            DVec3::new(0.0, 1.0, -0.1),
            true,
        ),
        arm(
            "LUPA",
            along(LEFT_SHOULDER, LEFT_ELBOW, 0.5),
            DVec3::new(0.0, 0.5, -1.0),
            (LEFT_SHOULDER, LEFT_ELBOW),
        ),
        arm(
            "LELB",
            at(LEFT_ELBOW, DVec3::new(0.0, 0.0, 0.0)),
            DVec3::new(0.0, 0.3, -1.0),
            (LEFT_SHOULDER, LEFT_ELBOW),
        ),
        arm(
            "LFRM",
            along(LEFT_ELBOW, LEFT_WRIST, 0.5),
            DVec3::new(0.0, 1.0, -0.4),
            (LEFT_ELBOW, LEFT_WRIST),
        ),
        arm(
            "LWRA",
            at(LEFT_WRIST, DVec3::new(0.0, 0.0, 0.0)),
            DVec3::new(0.0, 0.0, 1.0),
            (LEFT_ELBOW, LEFT_WRIST),
        ),
        arm(
            "LWRB",
            at(LEFT_WRIST, DVec3::new(0.0, 0.0, 0.0)),
            DVec3::new(0.0, 0.0, -1.0),
            (LEFT_ELBOW, LEFT_WRIST),
        ),
        arm(
            "LFIN",
            along(LEFT_WRIST, LEFT_HAND, 0.5),
            DVec3::new(0.0, 1.0, 0.0),
            (LEFT_WRIST, LEFT_HAND),
        ),
        def(
            "LFWT",
            at(LEFT_HIP, DVec3::new(0.03, 0.08, 0.0)),
            DVec3::new(0.3, 0.0, 1.0),
            true,
        ),
        def(
            "LBWT",
            at(LEFT_HIP, DVec3::new(-0.03, 0.08, 0.0)),
            DVec3::new(0.25, 0.0, -1.0),
            true,
        ),
        def(
            "LTHI",
            along(LEFT_HIP, LEFT_KNEE, 0.55),
            DVec3::new(1.0, 0.0, 0.2),
            true,
        ),
        def(
            "LKNE",
            at(LEFT_KNEE, DVec3::new(0.0, 0.0, 0.0)),
            DVec3::new(1.0, 0.0, 0.0),
            true,
        ),
        def(
            "LSHN",
            along(LEFT_KNEE, LEFT_ANKLE, 0.5),
            DVec3::new(1.0, 0.0, 0.3),
            true,
        ),
        def(
            "LANK",
            at(LEFT_ANKLE, DVec3::new(0.0, 0.0, 0.0)),
            DVec3::new(1.0, 0.0, 0.0),
            true,
        ),
        def(
            "LHEE",
            at(LEFT_ANKLE, DVec3::new(0.0, -0.04, 0.0)),
            DVec3::new(0.0, 0.0, -1.0),
            true,
        ),
        def(
            "LTOE",
            at(LEFT_FOOT, DVec3::new(0.0, 0.0, 0.04)),
            DVec3::new(0.0, 1.0, 0.3),
            true,
        ),
        def(
            "LMT5",
            at(LEFT_FOOT, DVec3::new(0.0, 0.0, 0.0)),
            DVec3::new(1.0, 0.3, 0.0),
            true,
        ),
    ]
};

/// The sites `ext67` adds to [`DEFINITIONS`], all mirrored.
const EXTRA_67: &[Definition] = {
    use joints::*;
    &[
        arm(
            "LUPF",
            along(LEFT_SHOULDER, LEFT_ELBOW, 0.45),
            DVec3::new(0.0, 0.2, 1.0),
            (LEFT_SHOULDER, LEFT_ELBOW),
        ),
        arm(
            "LFRF",
            along(LEFT_ELBOW, LEFT_WRIST, 0.4),
            DVec3::new(0.0, -0.3, 1.0),
            (LEFT_ELBOW, LEFT_WRIST),
        ),
        arm(
            "LELM",
            at(LEFT_ELBOW, DVec3::new(0.0, 0.0, 0.0)),
            DVec3::new(0.0, -0.2, 1.0),
            (LEFT_SHOULDER, LEFT_ELBOW),
        ),
        def(
            "LTHF",
            along(LEFT_HIP, LEFT_KNEE, 0.4),
            DVec3::new(0.0, 0.0, 1.0),
            true,
        ),
        def(
            "LTHB",
            along(LEFT_HIP, LEFT_KNEE, 0.5),
            DVec3::new(0.0, 0.0, -1.0),
            true,
        ),
        def(
            "LKNM",
            at(LEFT_KNEE, DVec3::new(0.0, 0.0, 0.0)),
            DVec3::new(-1.0, 0.0, 0.0),
            true,
        ),
        def(
            "LSHB",
            along(LEFT_KNEE, LEFT_ANKLE, 0.35),
            DVec3::new(0.0, 0.0, -1.0),
            true,
        ),
        def(
            "LANM",
            at(LEFT_ANKLE, DVec3::new(0.0, 0.0, 0.0)),
            DVec3::new(-1.0, 0.0, 0.0),
            true,
        ),
        def(
            "LMT1",
            at(LEFT_FOOT, DVec3::new(0.0, 0.0, 0.0)),
            DVec3::new(-1.0, 0.3, 0.0),
            true,
        ),
        def(
            "LCHE",
            between(NECK, SPINE3, 0.5, DVec3::new(0.1, 0.0, 0.0)),
            DVec3::new(0.0, 0.0, 1.0),
            true,
        ),
        def(
            "LSCA",
            between(NECK, SPINE3, 0.45, DVec3::new(0.09, 0.0, 0.0)),
            DVec3::new(0.0, 0.0, -1.0),
            true,
        ),
        def(
            "LABD",
            at(SPINE1, DVec3::new(0.07, 0.0, 0.0)),
            DVec3::new(0.0, 0.0, 1.0),
            true,
        ),
        def(
            "LGTR",
            at(LEFT_HIP, DVec3::new(0.0, -0.02, 0.0)),
            DVec3::new(1.0, 0.0, 0.0),
            true,
        ),
    ]
};

/// Sites other protocols mark: the sacrum, T8 and the xiphoid (Plug-in Gait, ISB), the second
/// and fifth metacarpal heads, the fibula head and tibial tuberosity (ISB), and the six markers
/// of thigh and shank cluster plates (OpenSim gait), the plates on the lateral side.
const LAB_SITES: &[Definition] = {
    use joints::*;
    &[
        def(
            "SACR",
            at(PELVIS, DVec3::new(0.0, 0.04, 0.0)),
            DVec3::new(0.0, 0.0, -1.0),
            false,
        ),
        def(
            "TV8",
            along(NECK, SPINE3, 0.45),
            DVec3::new(0.0, 0.0, -1.0),
            false,
        ),
        def(
            "SXS",
            along(NECK, SPINE3, 0.85),
            DVec3::new(0.0, 0.0, 1.0),
            false,
        ),
        arm(
            "LHM2",
            along(LEFT_WRIST, LEFT_HAND, 0.7),
            DVec3::new(0.0, 0.3, 1.0),
            (LEFT_WRIST, LEFT_HAND),
        ),
        arm(
            "LHM5",
            along(LEFT_WRIST, LEFT_HAND, 0.7),
            DVec3::new(0.0, 0.3, -1.0),
            (LEFT_WRIST, LEFT_HAND),
        ),
        def(
            "LFAX",
            along(LEFT_KNEE, LEFT_ANKLE, 0.12),
            DVec3::new(1.0, 0.0, -0.3),
            true,
        ),
        def(
            "LTTC",
            along(LEFT_KNEE, LEFT_ANKLE, 0.15),
            DVec3::new(0.0, 0.0, 1.0),
            true,
        ),
        def(
            "LTC1",
            along(LEFT_HIP, LEFT_KNEE, 0.5),
            DVec3::new(1.0, 0.0, 0.4),
            true,
        ),
        def(
            "LTC2",
            along(LEFT_HIP, LEFT_KNEE, 0.65),
            DVec3::new(1.0, 0.0, 0.0),
            true,
        ),
        def(
            "LTC3",
            along(LEFT_HIP, LEFT_KNEE, 0.65),
            DVec3::new(1.0, 0.0, 0.7),
            true,
        ),
        def(
            "LSC1",
            along(LEFT_KNEE, LEFT_ANKLE, 0.4),
            DVec3::new(1.0, 0.0, 0.4),
            true,
        ),
        def(
            "LSC2",
            along(LEFT_KNEE, LEFT_ANKLE, 0.55),
            DVec3::new(1.0, 0.0, 0.0),
            true,
        ),
        def(
            "LSC3",
            along(LEFT_KNEE, LEFT_ANKLE, 0.55),
            DVec3::new(1.0, 0.0, 0.7),
            true,
        ),
    ]
};

/// The landmark called `name` and whether it is the mirror of its definition: `Rxxx` is the
/// mirror of a mirrored `Lxxx`.
fn landmark(name: &str) -> Option<(&'static Definition, bool)> {
    let all = || DEFINITIONS.iter().chain(EXTRA_67).chain(LAB_SITES);
    if let Some(d) = all().find(|d| d.label == name) {
        return Some((d, false));
    }
    let left = format!("L{}", name.strip_prefix('R')?);
    all()
        .find(|d| d.mirrored && d.label == left)
        .map(|d| (d, true))
}

/// Ray parameter of the first crossing of `origin + s dir` (s > 0) with triangle `p`
/// (Möller–Trumbore).
fn ray_hit(origin: DVec3, dir: DVec3, p: [DVec3; 3]) -> Option<f64> {
    let e1 = p[1] - p[0];
    let e2 = p[2] - p[0];
    let h = dir.cross(e2);
    let det = e1.dot(h);
    if det.abs() < 1e-14 {
        return None;
    }
    let s = origin - p[0];
    let u = s.dot(h) / det;
    let q = s.cross(e1);
    let v = dir.dot(q) / det;
    let t = e2.dot(q) / det;
    (u >= 0.0 && v >= 0.0 && u + v <= 1.0 && t > 0.0).then_some(t)
}

/// Places the CMU 41 markers on `model` (SMPL-24 joint tree).
pub fn place(model: &Model) -> Result<MarkerLayout, MoshError> {
    place_set(
        model,
        markerset_catalog::find(NAME).expect("cmu41 is built in"),
    )
}

/// Places the built-in set called `name` ([`markerset_catalog::SETS`]) on `model`; `None` for
/// other names.
pub fn place_named(model: &Model, name: &str) -> Option<Result<MarkerLayout, MoshError>> {
    markerset_catalog::find(name).map(|set| place_set(model, set))
}

/// The layout called `name` for `model`: a set placed on it ([`markerset_catalog::SETS`]), else
/// [`layout_file`].
pub fn layout_on(model: &Model, name: &str) -> Result<MarkerLayout, MoshError> {
    place_named(model, name).unwrap_or_else(|| layout_file(name))
}

/// A built-in file layout or a moshpp JSON path ([`MarkerLayout::load`]).
pub fn layout_file(name: &str) -> Result<MarkerLayout, MoshError> {
    MarkerLayout::load(name).map_err(|e| {
        MoshError::Input(format!(
            "marker layout {name}: {e} (sets placed on the model: {})",
            markerset_catalog::names()
        ))
    })
}

/// Name of the CMU 41-marker layout of a model: placed on it for the built-in model
/// (`builtin`), the moshpp file `cmu41-smpl` for SMPL files.
pub fn default_layout(builtin: bool) -> &'static str {
    if builtin {
        NAME
    } else {
        "cmu41-smpl"
    }
}

/// Places `set` on `model`: each marker is the vertex nearest to where its landmark's ray first
/// leaves the rest-pose mesh; skin markers and cluster markers form one markerset each.
pub fn place_set(model: &Model, set: &SetSpec) -> Result<MarkerLayout, MoshError> {
    if model.num_joints() != 24 {
        return Err(MoshError::Input(format!(
            "{}: placing marker set {} needs the 24-joint SMPL tree, found {} joints",
            model.source,
            set.name,
            model.num_joints()
        )));
    }
    let joints = model.regress_joints(&model.v_template);
    let place_all = |entries: &mut dyn Iterator<Item = &(&str, &str)>| {
        let mut indices = std::collections::BTreeMap::new();
        for &(label, name) in entries {
            let (d, mirror) = landmark(name).ok_or_else(|| {
                MoshError::Input(format!(
                    "marker set {}: {label} names no landmark {name}",
                    set.name
                ))
            })?;
            let sides: &[bool] = match (d.mirrored, mirror) {
                (true, false) => &[false, true],
                _ => &[mirror],
            };
            for &right in sides {
                let vertex = place_site(model, &joints, d, right)?;
                let label = match right && !mirror {
                    true => format!("R{}", &label[1..]),
                    false => label.to_string(),
                };
                indices.insert(label, vertex);
            }
        }
        Ok::<_, MoshError>(indices)
    };
    let template = format!("{} ({} vertices)", model.source, model.num_vertices());
    let marker_set = |kind: &str, distance: f64, indices| {
        let mut extra = serde_json::Map::new();
        extra.insert("type".into(), kind.into());
        extra.insert("template".into(), template.clone().into());
        MarkerSet {
            distance_from_skin: distance,
            marker_radius: DISTANCE_FROM_SKIN,
            indices,
            extra,
        }
    };
    let mut markersets = vec![marker_set(
        "ball",
        DISTANCE_FROM_SKIN,
        place_all(&mut set.skin.iter().flat_map(|l| l.iter()))?,
    )];
    if !set.clusters.is_empty() {
        markersets.push(marker_set(
            CLUSTER_TYPE,
            CLUSTER_DISTANCE,
            place_all(&mut set.clusters.iter())?,
        ));
    }
    Ok(MarkerLayout {
        markersets,
        extra: serde_json::Map::new(),
    })
}

/// The `type` of a markerset of cluster markers (on rigid plates, off the skin).
pub const CLUSTER_TYPE: &str = "cluster";

/// The vertex of landmark `d` (its mirror when `right`): nearest to where the ray first leaves
/// the rest mesh.
fn place_site(
    model: &Model,
    joints: &[DVec3],
    d: &Definition,
    right: bool,
) -> Result<u32, MoshError> {
    let verts = &model.v_template;
    let flip = |v: DVec3| DVec3::new(if right { -v.x } else { v.x }, v.y, v.z);
    let side = |j: usize| if right { joints::mirror(j) } else { j };
    let origin = joints[side(d.anchor.from)].lerp(joints[side(d.anchor.to)], d.anchor.t)
        + flip(d.anchor.offset);
    let mut dir = flip(d.dir);
    if let Some((a, b)) = d.limb {
        let axis = (joints[side(b)] - joints[side(a)]).normalize();
        dir -= axis * dir.dot(axis);
    }
    let dir = dir.normalize();
    let hit = model
        .faces
        .iter()
        .filter_map(|f| {
            let p = f.map(|v| verts[v as usize]);
            ray_hit(origin, dir, p).map(|s| (s, *f))
        })
        .min_by(|a, b| a.0.total_cmp(&b.0));
    let Some((s, face)) = hit else {
        return Err(MoshError::Input(format!(
            "{}: ray of landmark {} misses the mesh",
            model.source, d.label
        )));
    };
    let point = origin + dir * s;
    Ok(*face
        .iter()
        .min_by(|a, b| {
            verts[**a as usize]
                .distance(point)
                .total_cmp(&verts[**b as usize].distance(point))
        })
        .expect("a face has three corners"))
}
