//! The vertical axis of a capture's world, and the rotation that takes it to glTF's +Y up.
//!
//! Motion-capture worlds are Z-up (Vicon, CMU) or Y-up depending on the vendor, while glTF
//! requires +Y up. An animated glTF of a capture therefore carries the rotation that maps
//! the capture's up axis to +Y (the shortest one, so Blender's Y-up → Z-up import shows a
//! Z-up capture in its own coordinates). The up axis comes from the user, the file, or the
//! body itself ([`Axis::of_body`], [`body_up`]).

use std::fmt;
use std::str::FromStr;

use glam::{DQuat, DVec3};

use super::{ExportError, Motion};
use crate::Model;

/// A signed coordinate axis: ±x, ±y or ±z (built by parsing, [`Axis::nearest`] or the
/// constants, so always valid).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Axis {
    /// 0 = x, 1 = y, 2 = z.
    index: usize,
    /// Whether the axis points along −index.
    negative: bool,
}

impl Axis {
    /// +Y, glTF's and SMPL's up.
    pub const Y: Axis = Axis {
        index: 1,
        negative: false,
    };
    /// +Z, the up of most motion-capture worlds.
    pub const Z: Axis = Axis {
        index: 2,
        negative: false,
    };

    /// The axis as a unit vector.
    pub fn vector(self) -> DVec3 {
        let mut v = DVec3::ZERO;
        v[self.index] = if self.negative { -1.0 } else { 1.0 };
        v
    }

    /// The signed axis nearest to `direction` (largest component by magnitude); `None` for a
    /// zero or non-finite vector.
    pub fn nearest(direction: DVec3) -> Option<Axis> {
        if !direction.is_finite() || direction == DVec3::ZERO {
            return None;
        }
        let abs = direction.abs();
        let index = (0..3).max_by(|&a, &b| abs[a].total_cmp(&abs[b]))?;
        Some(Axis {
            index,
            negative: direction[index] < 0.0,
        })
    }

    /// The shortest rotation taking this axis to +Y: for +Z a −90° turn about x, so
    /// (x, y, z) ↦ (x, z, −y); for −Y a half turn about x.
    pub fn to_y_up(self) -> DQuat {
        if self == Axis::Y {
            return DQuat::IDENTITY;
        }
        let from = self.vector();
        if from == -DVec3::Y {
            return DQuat::from_rotation_x(std::f64::consts::PI);
        }
        DQuat::from_rotation_arc(from, DVec3::Y)
    }

    /// The up axis of a body moving through `motion`: its [`body_up`] direction snapped to
    /// the nearest axis.
    pub fn of_body(model: &Model, motion: &Motion) -> Result<Axis, ExportError> {
        Axis::nearest(body_up(model, motion)?).ok_or_else(|| {
            ExportError::input(
                "poses",
                "the body's pelvis-to-head direction averages to zero",
            )
        })
    }

    /// This axis or its opposite, whichever points along `direction` (this one when
    /// `direction` is perpendicular to it).
    pub fn signed_along(self, direction: DVec3) -> Axis {
        let along = direction[self.index];
        Axis {
            negative: if along == 0.0 {
                self.negative
            } else {
                along < 0.0
            },
            ..self
        }
    }
}

/// The mean direction from the root joint of a body moving through `motion` (the pelvis) to
/// its highest rest joint (the head; SMPL models stand along +Y), over the frames: a vector
/// of length ≤ 1, near 1 when the body keeps one posture.
pub fn body_up(model: &Model, motion: &Motion) -> Result<DVec3, ExportError> {
    let k = model.num_joints();
    motion.validate(k)?;
    let rest = model.rest_joints(motion.betas);
    let head = (0..k)
        .max_by(|&a, &b| rest[a].y.total_cmp(&rest[b].y))
        .filter(|&h| h != 0)
        .ok_or_else(|| {
            ExportError::input("joints", "no joint above the root to tell the body's up")
        })?;
    let mut sum = DVec3::ZERO;
    for t in 0..motion.num_frames() {
        let rig = crate::kinematics::Rig::new(model, rest.clone(), motion.pose(t, k));
        let spine = rig.world_trans[head] - rig.world_trans[0];
        sum += spine.normalize_or_zero();
    }
    Ok(sum / motion.num_frames() as f64)
}

/// Where the up axis of a motion's world comes from: `auto` or an axis (`"auto"`, `"-z"`, ...).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Up {
    /// Inferred from the capture's screen axis if any, else the body.
    Auto,
    /// Given by the user.
    Given(Axis),
}

impl Up {
    /// The axis this names, for `Auto` inferred from the body of `motion` and `screen` (a
    /// capture's POINT:Y_SCREEN, if any); and how it was found. Vendors disagree on Y_SCREEN's
    /// sign (Qualisys writes -Z for a Z-up world), so it gives the axis and the body the sign.
    pub fn resolve(
        self,
        screen: Option<Axis>,
        model: &Model,
        motion: &Motion,
    ) -> Result<(Axis, &'static str), ExportError> {
        Ok(match (self, screen) {
            (Up::Given(axis), _) => (axis, "given"),
            (Up::Auto, Some(screen)) => (
                screen.signed_along(body_up(model, motion)?),
                "the capture's screen-up axis (C3D POINT:Y_SCREEN), signed pelvis to head",
            ),
            (Up::Auto, None) => (
                Axis::of_body(model, motion)?,
                "the body's pelvis-to-head direction",
            ),
        })
    }
}

impl FromStr for Up {
    type Err = String;

    /// `auto` (case ignored) or an axis as [`Axis`] parses it.
    fn from_str(s: &str) -> Result<Up, String> {
        match s.trim().eq_ignore_ascii_case("auto") {
            true => Ok(Up::Auto),
            false => s.parse().map(Up::Given),
        }
    }
}

impl fmt::Display for Axis {
    /// `+x`, `-z`, ...
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        let sign = if self.negative { '-' } else { '+' };
        write!(f, "{sign}{}", ["x", "y", "z"][self.index])
    }
}

impl FromStr for Axis {
    type Err = String;

    /// `x`, `+y`, `-Z`, ... (case ignored; no sign means +).
    fn from_str(s: &str) -> Result<Axis, String> {
        let t = s.trim().to_ascii_lowercase();
        let (negative, name) = match t.strip_prefix('-') {
            Some(rest) => (true, rest),
            None => (false, t.strip_prefix('+').unwrap_or(&t)),
        };
        match name {
            "x" | "y" | "z" => Ok(Axis {
                index: usize::from(name.as_bytes()[0] - b'x'),
                negative,
            }),
            _ => Err(format!(
                "{s:?} is not an axis (expected x, y, z, -x, -y or -z)"
            )),
        }
    }
}
