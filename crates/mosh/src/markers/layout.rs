//! moshpp's JSON marker layout: marker sets with a skin offset and marker radius, each mapping
//! marker labels to body-model vertex ids. Read, validated, written back (unknown fields kept).

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::LayoutError;

/// Built-in layouts addressable by name in [`MarkerLayout::load`].
pub const BUILTIN_LAYOUTS: &[(&str, &str)] =
    &[("cmu41-smpl", include_str!("../../data/cmu41_smpl.json"))];

/// Largest accepted marker offset from the skin and marker radius: 10 cm (real markers sit
/// 0.5–2 cm off the skin; a larger value is a unit mistake such as millimetres).
pub const MAX_MARKER_OFFSET: f64 = 0.1;

/// A marker layout: one or more marker sets (moshpp `{"markersets": [...]}`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MarkerLayout {
    /// The marker sets; a label appears in at most one of them.
    pub markersets: Vec<MarkerSet>,
    /// Top-level fields other than `markersets`, kept for writing back.
    #[serde(flatten)]
    pub extra: serde_json::Map<String, serde_json::Value>,
}

/// Markers sharing one physical marker type.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MarkerSet {
    /// Distance from the skin surface to the marker centre, metres.
    pub distance_from_skin: f64,
    /// Marker radius, metres.
    pub marker_radius: f64,
    /// Label → body-model vertex id.
    pub indices: BTreeMap<String, u32>,
    /// Set fields other than the three above (`type`, `template`, ...), kept for writing back.
    #[serde(flatten)]
    pub extra: serde_json::Map<String, serde_json::Value>,
}

/// One marker of a layout, flattened out of its set.
#[derive(Clone, Debug, PartialEq)]
pub struct LayoutMarker {
    /// The marker's label, e.g. `LFHD`.
    pub label: String,
    /// The body-model vertex it sits on.
    pub vertex: u32,
    /// Its set's distance from the skin surface to the marker centre, metres.
    pub distance_from_skin: f64,
    /// Its set's marker radius, metres.
    pub marker_radius: f64,
    /// Index of its set in [`MarkerLayout::markersets`].
    pub set: usize,
}

impl MarkerLayout {
    /// Loads a built-in layout by name (see [`BUILTIN_LAYOUTS`]) or a moshpp JSON file by path.
    pub fn load(name_or_path: &str) -> Result<MarkerLayout, LayoutError> {
        if let Some(layout) = Self::builtin(name_or_path) {
            return layout;
        }
        let path = Path::new(name_or_path);
        if !path.exists() {
            return Err(LayoutError::NotFound {
                name: name_or_path.to_string(),
                builtins: BUILTIN_LAYOUTS
                    .iter()
                    .map(|(n, _)| *n)
                    .collect::<Vec<_>>()
                    .join(", "),
            });
        }
        let text = std::fs::read_to_string(path).map_err(|source| LayoutError::Io {
            source_name: name_or_path.to_string(),
            source,
        })?;
        Self::from_json_str(&text, name_or_path)
    }

    /// The built-in layout of that name, if there is one.
    pub fn builtin(name: &str) -> Option<Result<MarkerLayout, LayoutError>> {
        BUILTIN_LAYOUTS
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(n, text)| Self::from_json_str(text, n))
    }

    /// Parses and validates moshpp JSON; `source_name` names the input in errors.
    pub fn from_json_str(text: &str, source_name: &str) -> Result<MarkerLayout, LayoutError> {
        // A UTF-8 byte-order mark, as some Windows editors write, is not JSON.
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let layout: MarkerLayout =
            serde_json::from_str(text).map_err(|source| LayoutError::Json {
                source_name: source_name.to_string(),
                source,
            })?;
        layout.validate(source_name)?;
        Ok(layout)
    }

    /// Checks offsets are finite and within 0..=[`MAX_MARKER_OFFSET`], there is a marker, and
    /// labels are unique.
    pub fn validate(&self, source_name: &str) -> Result<(), LayoutError> {
        let mut seen: BTreeMap<&str, usize> = BTreeMap::new();
        for (set, ms) in self.markersets.iter().enumerate() {
            for (field, value) in [
                ("distance_from_skin", ms.distance_from_skin),
                ("marker_radius", ms.marker_radius),
            ] {
                if !(0.0..=MAX_MARKER_OFFSET).contains(&value) {
                    return Err(LayoutError::BadLength {
                        source_name: source_name.to_string(),
                        set,
                        field,
                        found: value,
                    });
                }
            }
            for label in ms.indices.keys() {
                if let Some(first) = seen.insert(label, set) {
                    return Err(LayoutError::DuplicateLabel {
                        source_name: source_name.to_string(),
                        label: label.clone(),
                        first,
                        second: set,
                    });
                }
            }
        }
        if seen.is_empty() {
            return Err(LayoutError::Empty {
                source_name: source_name.to_string(),
            });
        }
        Ok(())
    }

    /// Checks every vertex id is below `num_vertices` (the body model's vertex count).
    pub fn check_vertices(&self, num_vertices: usize) -> Result<(), LayoutError> {
        match self
            .markers()
            .into_iter()
            .find(|m| m.vertex as usize >= num_vertices)
        {
            Some(m) => Err(LayoutError::VertexOutOfRange {
                label: m.label,
                vertex: m.vertex,
                num_vertices,
            }),
            None => Ok(()),
        }
    }

    /// All markers, sorted by label.
    pub fn markers(&self) -> Vec<LayoutMarker> {
        let mut out: Vec<LayoutMarker> = self
            .markersets
            .iter()
            .enumerate()
            .flat_map(|(set, ms)| {
                ms.indices.iter().map(move |(label, &vertex)| LayoutMarker {
                    label: label.clone(),
                    vertex,
                    distance_from_skin: ms.distance_from_skin,
                    marker_radius: ms.marker_radius,
                    set,
                })
            })
            .collect();
        out.sort_by(|a, b| a.label.cmp(&b.label));
        out
    }

    /// The marker with this exact label.
    pub fn marker(&self, label: &str) -> Option<LayoutMarker> {
        self.markersets.iter().enumerate().find_map(|(set, ms)| {
            ms.indices.get(label).map(|&vertex| LayoutMarker {
                label: label.to_string(),
                vertex,
                distance_from_skin: ms.distance_from_skin,
                marker_radius: ms.marker_radius,
                set,
            })
        })
    }

    /// Number of markers over all sets.
    pub fn len(&self) -> usize {
        self.markersets.iter().map(|ms| ms.indices.len()).sum()
    }

    /// True when no set has a marker.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Pretty moshpp JSON.
    pub fn to_json_string(&self) -> String {
        // Serialising maps of strings and finite numbers cannot fail.
        serde_json::to_string_pretty(self).expect("marker layout serialises")
    }

    /// Writes moshpp JSON atomically ([`bodykit_io::atomic`]).
    pub fn save(&self, path: &Path) -> Result<(), LayoutError> {
        let json = self.to_json_string();
        Ok(bodykit_io::atomic::write_bytes(path, json.as_bytes())?)
    }
}
