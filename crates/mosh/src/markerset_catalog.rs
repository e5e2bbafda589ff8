//! The built-in marker sets: each names a lab protocol's labels and the anatomical landmark of
//! [`crate::markerset_default`] each label sits on, so that one landmark description serves every
//! protocol that marks the same site (CMU's `LFWT`, Plug-in Gait's `LASI` and ISB's `L_IAS` are
//! all the left anterior superior iliac spine).
//!
//! An entry `(label, landmark)` whose landmark is a left-side one places both sides: the label
//! as given and its mirror, `R` for the leading `L` (`LASI` → `RASI`, `L_IAS` → `R_IAS`).

/// Distance of a cluster marker's centre from the skin (plate, base and radius), metres: a
/// first guess, replaced by the measured offset when the cluster is attached to a capture.
pub const CLUSTER_DISTANCE: f64 = 0.03;

/// One built-in set.
#[derive(Clone, Copy, Debug)]
pub struct SetSpec {
    /// Name as given to `--markerset` and `markers show`.
    pub name: &'static str,
    /// What protocol it is, one line.
    pub description: &'static str,
    /// Skin markers: (label, landmark) lists, concatenated.
    pub skin: &'static [&'static [(&'static str, &'static str)]],
    /// Markers on rigid plates (clusters), (label, landmark): placed [`CLUSTER_DISTANCE`] off
    /// the skin, in a markerset of type `cluster`.
    pub clusters: &'static [(&'static str, &'static str)],
}

/// Head band, spine and sternum markers of CMU, Plug-in Gait and OpenSim alike.
const HEAD_TRUNK: &[(&str, &str)] = &[
    ("LFHD", "LFHD"),
    ("LBHD", "LBHD"),
    ("C7", "C7"),
    ("T10", "T10"),
    ("CLAV", "CLAV"),
    ("STRN", "STRN"),
];

/// Arm markers of CMU and Plug-in Gait alike.
const ARMS: &[(&str, &str)] = &[
    ("LSHO", "LSHO"),
    ("LUPA", "LUPA"),
    ("LELB", "LELB"),
    ("LFRM", "LFRM"),
    ("LWRA", "LWRA"),
    ("LWRB", "LWRB"),
    ("LFIN", "LFIN"),
];

/// CMU's back, pelvis and leg markers.
const CMU_LOWER: &[(&str, &str)] = &[
    ("RBAC", "RBAC"),
    ("LFWT", "LFWT"),
    ("LBWT", "LBWT"),
    ("LTHI", "LTHI"),
    ("LKNE", "LKNE"),
    ("LSHN", "LSHN"),
    ("LANK", "LANK"),
    ("LHEE", "LHEE"),
    ("LTOE", "LTOE"),
    ("LMT5", "LMT5"),
];

/// The soft and medial sites the thesis' 67-marker set adds to CMU's 41.
const EXTRA_67: &[(&str, &str)] = &[
    ("LUPF", "LUPF"),
    ("LFRF", "LFRF"),
    ("LELM", "LELM"),
    ("LTHF", "LTHF"),
    ("LTHB", "LTHB"),
    ("LKNM", "LKNM"),
    ("LSHB", "LSHB"),
    ("LANM", "LANM"),
    ("LMT1", "LMT1"),
    ("LCHE", "LCHE"),
    ("LSCA", "LSCA"),
    ("LABD", "LABD"),
    ("LGTR", "LGTR"),
];

/// Vicon Plug-in Gait, lower body (with the optional sacrum marker in place of the PSIS pair).
const PIG_LOWER: &[(&str, &str)] = &[
    ("LASI", "LFWT"),
    ("LPSI", "LBWT"),
    ("SACR", "SACR"),
    ("LTHI", "LTHI"),
    ("LKNE", "LKNE"),
    ("LTIB", "LSHN"),
    ("LANK", "LANK"),
    ("LHEE", "LHEE"),
    ("LTOE", "LTOE"),
];

/// Plug-in Gait's back marker: CMU's RBAC.
const PIG_BACK: &[(&str, &str)] = &[("RBAK", "RBAC")];

/// The ISB-recommended bony landmarks as Qualisys' sports marker set labels them.
const ISB: &[(&str, &str)] = &[
    ("L_HDF", "LFHD"),
    ("L_HDB", "LBHD"),
    ("CV7", "C7"),
    ("TV8", "TV8"),
    ("SNJ", "CLAV"),
    ("SXS", "SXS"),
    ("L_SCAP", "LSCA"),
    ("L_SAJ", "LSHO"),
    ("L_HLE", "LELB"),
    ("L_HME", "LELM"),
    ("L_RSP", "LWRA"),
    ("L_UHE", "LWRB"),
    ("L_HM2", "LHM2"),
    ("L_HM5", "LHM5"),
    ("L_IAS", "LFWT"),
    ("L_IPS", "LBWT"),
    ("L_FTC", "LGTR"),
    ("L_FLE", "LKNE"),
    ("L_FME", "LKNM"),
    ("L_FAX", "LFAX"),
    ("L_TTC", "LTTC"),
    ("L_FAL", "LANK"),
    ("L_TAM", "LANM"),
    ("L_FCC", "LHEE"),
    ("L_FM1", "LMT1"),
    ("L_FM5", "LMT5"),
];

/// OpenSim's gait markers (walking2 and the Gait2392 examples) besides [`HEAD_TRUNK`].
const OPENSIM: &[(&str, &str)] = &[
    ("LASI", "LFWT"),
    ("LPSI", "LBWT"),
    ("LLFC", "LKNE"),
    ("LMFC", "LKNM"),
    ("LLMAL", "LANK"),
    ("LMMAL", "LANM"),
    ("LCAL", "LHEE"),
    ("LMT1", "LMT1"),
    ("LMT2", "LTOE"),
    ("LMT5", "LMT5"),
];

/// OpenSim's thigh and shank clusters: three markers on a plate on each segment.
const OPENSIM_CLUSTERS: &[(&str, &str)] = &[
    ("LTH1", "LTC1"),
    ("LTH2", "LTC2"),
    ("LTH3", "LTC3"),
    ("LTB1", "LSC1"),
    ("LTB2", "LSC2"),
    ("LTB3", "LSC3"),
];

/// Every built-in set, in the order `markers list` shows them.
pub const SETS: &[SetSpec] = &[
    SetSpec {
        name: "cmu41",
        description: "CMU Graphics Lab 41-marker full body (Vicon, LFWT/LBWT pelvis)",
        skin: &[HEAD_TRUNK, ARMS, CMU_LOWER],
        clusters: &[],
    },
    SetSpec {
        name: "ext67",
        description: "MoSh's 67 markers: cmu41 plus 26 soft-tissue and medial sites",
        skin: &[HEAD_TRUNK, ARMS, CMU_LOWER, EXTRA_67],
        clusters: &[],
    },
    SetSpec {
        name: "pig-full",
        description: "Vicon Plug-in Gait full body (39 markers, SACR optional)",
        skin: &[HEAD_TRUNK, ARMS, PIG_BACK, PIG_LOWER],
        clusters: &[],
    },
    SetSpec {
        name: "pig-lower",
        description: "Vicon Plug-in Gait lower body (16 markers, SACR optional)",
        skin: &[PIG_LOWER],
        clusters: &[],
    },
    SetSpec {
        name: "isb",
        description: "ISB bony landmarks, Qualisys sports-set names (L_IAS, SXS, CV7, L_FLE ...)",
        skin: &[ISB],
        clusters: &[],
    },
    SetSpec {
        name: "opensim-gait",
        description: "OpenSim gait markers with thigh and shank clusters (LTH1-3, LTB1-3)",
        skin: &[HEAD_TRUNK, OPENSIM],
        clusters: OPENSIM_CLUSTERS,
    },
];

/// The built-in set called `name`.
pub fn find(name: &str) -> Option<&'static SetSpec> {
    SETS.iter().find(|s| s.name == name)
}

/// Every built-in set's name, comma-separated, for messages.
pub fn names() -> String {
    SETS.iter().map(|s| s.name).collect::<Vec<_>>().join(", ")
}
