//! Matching C3D point labels to a marker layout: subject prefixes stripped, case ignored,
//! vendor aliases applied; unlabelled, computed and unknown points ignored with a reason.

use std::collections::BTreeMap;
use std::fmt;

use bodykit_c3d::{PointKind, Points};

use super::MarkerLayout;

/// Groups of names for the same anatomical marker in different conventions (CMU, Vicon
/// Plug-in Gait, ISB/Qualisys, OpenSim, Vicon shoulder models, Davis/BTS), upper case; a label
/// matches a layout label of its group when its own name is not in the layout.
pub const ALIASES: &[&[&str]] = &[
    // Head.
    &["LFHD", "L_HDF"],
    &["RFHD", "R_HDF"],
    &["LBHD", "L_HDB"],
    &["RBHD", "R_HDB"],
    // Trunk.
    &["C7", "CV7"],
    &["T8", "TV8"],
    &["T10", "TV10"],
    &["CLAV", "SNJ", "IJ"],
    &["STRN", "STER"],
    &["SXS", "XIPH", "PX"],
    &["RBAC", "RBAK"],
    &["LBAC", "LBAK"],
    &["LSCA", "L_SCAP"],
    &["RSCA", "R_SCAP"],
    // Arms.
    &["LSHO", "L_SAJ", "L SHOULD"],
    &["RSHO", "R_SAJ", "R SHOULD"],
    &["LFRM", "LFRA"],
    &["RFRM", "RFRA"],
    &["LELB", "L_HLE"],
    &["RELB", "R_HLE"],
    &["LELM", "L_HME"],
    &["RELM", "R_HME"],
    &["LWRA", "LWRR", "L_RSP"],
    &["RWRA", "RWRR", "R_RSP"],
    &["LWRB", "LWRU", "L_UHE"],
    &["RWRB", "RWRU", "R_UHE"],
    // Pelvis.
    &["LFWT", "LASI", "L_IAS", "ASISL", "L ASIS"],
    &["RFWT", "RASI", "R_IAS", "ASISR", "R ASIS"],
    &["LBWT", "LPSI", "L_IPS", "PSISL"],
    &["RBWT", "RPSI", "R_IPS", "PSISR"],
    &["SACR", "SACRUM"],
    &["LGTR", "L_FTC", "LTRO"],
    &["RGTR", "R_FTC", "RTRO"],
    // Legs.
    &["LKNE", "L_FLE", "LLFC", "L KNEE 1"],
    &["RKNE", "R_FLE", "RLFC", "R KNEE 1"],
    &["LKNM", "L_FME", "LMFC"],
    &["RKNM", "R_FME", "RMFC"],
    &["LSHN", "LTIB"],
    &["RSHN", "RTIB"],
    &["LANK", "L_FAL", "LLMAL", "L MALL"],
    &["RANK", "R_FAL", "RLMAL", "R MALL"],
    &["LANM", "L_TAM", "LMMAL"],
    &["RANM", "R_TAM", "RMMAL"],
    &["LHEE", "L_FCC", "LCAL", "L HEEL"],
    &["RHEE", "R_FCC", "RCAL", "R HEEL"],
    &["LMT1", "L_FM1"],
    &["RMT1", "R_FM1"],
    &["LMT5", "L_FM5", "L MET"],
    &["RMT5", "R_FM5", "R MET"],
    &["LTOE", "LMT2", "L_FM2"],
    &["RTOE", "RMT2", "R_FM2"],
];

/// Plug-in Gait segment codes whose `O`/`A`/`L`/`P` points are computed segment axes.
const PIG_SEGMENTS: &[&str] = &[
    "PEL", "LFE", "RFE", "LTI", "RTI", "LFO", "RFO", "LTO", "RTO", "HED", "TRX", "LCL", "RCL",
    "LHU", "RHU", "LRA", "RRA", "LHN", "RHN",
];

/// How C3D points map onto a layout.
#[derive(Clone, Debug, PartialEq)]
pub struct LabelMatch {
    /// (index of the point in the C3D labels, layout label), in C3D order.
    pub matched: Vec<(usize, String)>,
    /// Points not used, in C3D order.
    pub ignored: Vec<Ignored>,
    /// Layout labels no C3D point matched, sorted.
    pub missing: Vec<String>,
}

/// A C3D point that was not matched, and why.
#[derive(Clone, Debug, PartialEq)]
pub struct Ignored {
    /// Index of the point in the C3D labels.
    pub index: usize,
    /// Its label as written in the file.
    pub label: String,
    /// Why it was not matched.
    pub reason: IgnoreReason,
}

/// Why a C3D point was not matched to the layout.
#[derive(Clone, Debug, PartialEq)]
pub enum IgnoreReason {
    /// No name (`*12`, empty, `Unlabeled 3`): a marker the capture system could not identify.
    Unlabelled,
    /// The C3D file lists it as a model output (POINT:ANGLES, FORCES, MOMENTS, ...).
    ModelOutput(PointKind),
    /// Its name marks a computed point, not a physical marker; says which kind.
    Computed(&'static str),
    /// A physical marker the layout does not have.
    NotInLayout,
    /// Another point, earlier in the file, already matched the same layout label.
    Duplicate {
        /// C3D index of the point that matched the label first.
        first: usize,
    },
}

impl fmt::Display for IgnoreReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            IgnoreReason::Unlabelled => write!(f, "unlabelled point"),
            IgnoreReason::ModelOutput(kind) => write!(f, "model output ({kind}), not a marker"),
            IgnoreReason::Computed(what) => write!(f, "computed point ({what}), not a marker"),
            IgnoreReason::NotInLayout => write!(f, "marker not in the layout"),
            IgnoreReason::Duplicate { first } => {
                write!(f, "duplicate of point {first} for the same layout marker")
            }
        }
    }
}

/// The label without a subject prefix (`Male:LFHD` → `LFHD`) and surrounding blanks.
pub fn strip_prefix(label: &str) -> &str {
    label.rsplit(':').next().unwrap_or(label).trim()
}

/// Matches C3D labels to `layout` by name alone.
pub fn match_labels<S: AsRef<str>>(layout: &MarkerLayout, labels: &[S]) -> LabelMatch {
    let kinds = vec![PointKind::Marker; labels.len()];
    match_with_kinds(layout, labels, &kinds)
}

/// Matches a C3D file's points to `layout`, also using the file's own list of model outputs.
pub fn match_points(layout: &MarkerLayout, points: &Points) -> LabelMatch {
    match_with_kinds(layout, &points.labels, &points.kinds)
}

fn match_with_kinds<S: AsRef<str>>(
    layout: &MarkerLayout,
    labels: &[S],
    kinds: &[PointKind],
) -> LabelMatch {
    // Upper-cased layout label → layout label.
    let by_upper: BTreeMap<String, &str> = layout
        .markersets
        .iter()
        .flat_map(|ms| ms.indices.keys())
        .map(|l| (l.to_ascii_uppercase(), l.as_str()))
        .collect();
    let mut first_match: BTreeMap<&str, usize> = BTreeMap::new();
    let mut out = LabelMatch {
        matched: Vec::new(),
        ignored: Vec::new(),
        missing: Vec::new(),
    };
    for (index, label) in labels.iter().enumerate() {
        let label = label.as_ref();
        let kind = kinds.get(index).copied().unwrap_or(PointKind::Marker);
        let reason = if kind != PointKind::Marker {
            Err(IgnoreReason::ModelOutput(kind))
        } else {
            classify(&by_upper, label)
        };
        match reason.and_then(|target| match first_match.get(target) {
            Some(&first) => Err(IgnoreReason::Duplicate { first }),
            None => Ok(target),
        }) {
            Ok(target) => {
                first_match.insert(target, index);
                out.matched.push((index, target.to_string()));
            }
            Err(reason) => out.ignored.push(Ignored {
                index,
                label: label.to_string(),
                reason,
            }),
        }
    }
    out.missing = by_upper
        .values()
        .filter(|l| !first_match.contains_key(*l))
        .map(|l| l.to_string())
        .collect();
    out.missing.sort();
    out
}

/// The layout label a marker-kind point matches, or why it matches none.
fn classify<'a>(
    by_upper: &BTreeMap<String, &'a str>,
    label: &str,
) -> Result<&'a str, IgnoreReason> {
    let name = strip_prefix(label).to_ascii_uppercase();
    if is_unlabelled(&name) {
        return Err(IgnoreReason::Unlabelled);
    }
    if let Some(&target) = by_upper.get(&name) {
        return Ok(target);
    }
    let aliases = ALIASES
        .iter()
        .filter(|group| group.contains(&name.as_str()));
    for alias in aliases.flat_map(|group| group.iter()) {
        if let Some(&target) = by_upper.get(*alias) {
            return Ok(target);
        }
    }
    match computed_kind(&name) {
        Some(what) => Err(IgnoreReason::Computed(what)),
        None => Err(IgnoreReason::NotInLayout),
    }
}

/// `*12`, `UNLABELED 3`, empty: names given to points nobody identified (upper-cased input).
fn is_unlabelled(name: &str) -> bool {
    name.is_empty()
        || name.starts_with('*')
        || name.starts_with("UNLABELED")
        || name.starts_with("UNLABELLED")
}

/// What computed quantity an upper-cased name denotes, if its name says it is one.
fn computed_kind(name: &str) -> Option<&'static str> {
    const SUFFIXES: &[(&str, &str)] = &[
        ("ANGLES", "angle"),
        ("ANGLE", "angle"),
        ("FORCES", "force"),
        ("FORCE", "force"),
        ("MOMENTS", "moment"),
        ("MOMENT", "moment"),
        ("POWERS", "power"),
        ("POWER", "power"),
    ];
    if let Some((_, what)) = SUFFIXES
        .iter()
        .find(|(s, _)| name.len() > s.len() && name.ends_with(s))
    {
        return Some(what);
    }
    if name.contains("CENTREOFMASS") || name.contains("CENTEROFMASS") || name == "COM" {
        return Some("centre of mass");
    }
    if name.len() >= 4 && name.ends_with("JC") {
        return Some("joint centre");
    }
    let pig_axis = name.len() == 4
        && name
            .get(..3)
            .is_some_and(|segment| PIG_SEGMENTS.contains(&segment))
        && matches!(name.as_bytes()[3], b'O' | b'A' | b'L' | b'P');
    pig_axis.then_some("segment axis point")
}
