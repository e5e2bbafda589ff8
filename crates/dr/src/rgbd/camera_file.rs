//! `CAM.json`: the depth and colour cameras of a Kinect-like capture. `rt`/`t` map world to the
//! depth camera; the colour camera has its own intrinsics and sits at the depth camera shifted by
//! an offset (added to `t`, i.e. in depth-camera coordinates) that the fit estimates, starting from
//! `color_offset_guess`.

use std::path::Path;

use serde_json::Value;

use crate::camera::Camera;
use crate::DrError;

/// The intrinsic keys of each camera object, in file order.
const INTRINSIC_KEYS: [&str; 11] = [
    "fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3", "width", "height",
];

/// Depth and colour cameras of one capture (fixed for all views; the person turns).
#[derive(Clone, Debug, PartialEq)]
pub struct RgbdCameras {
    /// The depth camera, extrinsics included.
    pub depth: Camera,
    /// The colour camera's intrinsics and size, with the depth camera's extrinsics (offset 0).
    pub color: Camera,
    /// Start of the colour-camera offset, metres, depth-camera coordinates.
    pub color_offset_guess: [f64; 3],
}

impl RgbdCameras {
    /// The colour camera at `offset` from the depth camera.
    pub fn color_at(&self, offset: [f64; 3]) -> Camera {
        let mut c = self.color.clone();
        c.t = std::array::from_fn(|i| self.depth.t[i] + offset[i]);
        c
    }

    /// Reads `CAM.json`; errors name the file and the missing or malformed field.
    pub fn load(path: &Path) -> Result<Self, DrError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| DrError::invalid("camera file", format!("{}: {e}", path.display())))?;
        Self::parse(&text, &path.display().to_string())
    }

    /// Parses `CAM.json` text (`file` names it in errors).
    pub fn parse(text: &str, file: &str) -> Result<Self, DrError> {
        // A UTF-8 byte-order mark, as some Windows editors write, is not JSON.
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let root: Value = serde_json::from_str(text)
            .map_err(|e| DrError::invalid("camera file", format!("{file}: not JSON: {e}")))?;
        let vec3 = |key: &str| -> Result<[f64; 3], DrError> {
            let bad = || {
                DrError::invalid(
                    "camera file",
                    format!("{file}: field `{key}` must be an array of 3 finite numbers"),
                )
            };
            let a = root.get(key).ok_or_else(|| missing(file, key))?;
            let a = a.as_array().filter(|a| a.len() == 3).ok_or_else(bad)?;
            let mut out = [0.0; 3];
            for (o, v) in out.iter_mut().zip(a) {
                *o = v.as_f64().filter(|v| v.is_finite()).ok_or_else(bad)?;
            }
            Ok(out)
        };
        let (rt, t) = (vec3("rt")?, vec3("t")?);
        let color_offset_guess = vec3("color_offset_guess")?;
        let depth = camera(&root, "depth", file, rt, t)?;
        let color = camera(&root, "color", file, rt, t)?;
        Ok(RgbdCameras {
            depth,
            color,
            color_offset_guess,
        })
    }

    /// The `CAM.json` text of these cameras (the inverse of [`RgbdCameras::parse`]).
    pub fn to_json(&self) -> String {
        let cam = |c: &Camera| {
            let v = [
                c.fx,
                c.fy,
                c.cx,
                c.cy,
                c.dist[0],
                c.dist[1],
                c.dist[2],
                c.dist[3],
                c.dist[4],
                c.width as f64,
                c.height as f64,
            ];
            Value::Object(
                INTRINSIC_KEYS
                    .iter()
                    .zip(v)
                    .map(|(k, v)| (k.to_string(), Value::from(v)))
                    .collect(),
            )
        };
        serde_json::json!({
            "depth": cam(&self.depth),
            "color": cam(&self.color),
            "rt": self.depth.rt,
            "t": self.depth.t,
            "color_offset_guess": self.color_offset_guess,
        })
        .to_string()
    }
}

fn missing(file: &str, key: &str) -> DrError {
    DrError::invalid("camera file", format!("{file}: missing field `{key}`"))
}

/// Camera object `name` of the file with extrinsics `rt`, `t`, validated.
fn camera(
    root: &Value,
    name: &str,
    file: &str,
    rt: [f64; 3],
    t: [f64; 3],
) -> Result<Camera, DrError> {
    let obj = root.get(name).ok_or_else(|| missing(file, name))?;
    let mut v = [0.0; 11];
    for (o, key) in v.iter_mut().zip(INTRINSIC_KEYS) {
        let field = format!("{name}.{key}");
        *o = obj
            .get(key)
            .ok_or_else(|| missing(file, &field))?
            .as_f64()
            .filter(|v| v.is_finite())
            .ok_or_else(|| {
                DrError::invalid(
                    "camera file",
                    format!("{file}: field `{field}` must be a finite number"),
                )
            })?;
    }
    let size = |x: f64, key: &str| {
        if x >= 1.0 && x.fract() == 0.0 && x <= u32::MAX as f64 {
            Ok(x as u32)
        } else {
            Err(DrError::invalid(
                "camera file",
                format!("{file}: field `{name}.{key}` must be a positive integer, found {x}"),
            ))
        }
    };
    let cam = Camera {
        fx: v[0],
        fy: v[1],
        cx: v[2],
        cy: v[3],
        dist: [v[4], v[5], v[6], v[7], v[8]],
        rt,
        t,
        width: size(v[9], "width")?,
        height: size(v[10], "height")?,
    };
    cam.validate()
        .map_err(|e| DrError::invalid("camera file", format!("{file}: camera `{name}`: {e}")))?;
    Ok(cam)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cams() -> RgbdCameras {
        let mut depth = Camera::pinhole(100.0, 64, 48);
        depth.rt = [0.1, 0.2, 0.3];
        depth.t = [0.0, 0.5, 3.0];
        depth.dist = [0.01, -0.02, 0.0, 0.0, 0.001];
        let mut color = Camera::pinhole(120.0, 80, 60);
        color.rt = depth.rt;
        color.t = depth.t;
        RgbdCameras {
            depth,
            color,
            color_offset_guess: [0.025, 0.0, 0.0],
        }
    }

    #[test]
    fn json_round_trip() {
        let c = cams();
        assert_eq!(RgbdCameras::parse(&c.to_json(), "CAM.json").unwrap(), c);
        let bom = format!("\u{feff}{}", c.to_json());
        assert_eq!(RgbdCameras::parse(&bom, "CAM.json").unwrap(), c);
        assert_eq!(c.color_at([0.1, 0.0, 0.0]).t, [0.1, 0.5, 3.0]);
    }

    #[test]
    fn missing_and_bad_fields_are_named() {
        let full: Value = serde_json::from_str(&cams().to_json()).unwrap();
        for (path, expect) in [
            (&["depth", "fx"][..], "missing field `depth.fx`"),
            (&["color", "height"][..], "missing field `color.height`"),
            (&["rt"][..], "missing field `rt`"),
            (
                &["color_offset_guess"][..],
                "missing field `color_offset_guess`",
            ),
            (&["color"][..], "missing field `color`"),
        ] {
            let mut v = full.clone();
            let parent = path[..path.len() - 1]
                .iter()
                .fold(&mut v, |v, k| v.get_mut(*k).unwrap());
            parent.as_object_mut().unwrap().remove(path[path.len() - 1]);
            let err = RgbdCameras::parse(&v.to_string(), "CAM.json").unwrap_err();
            assert!(err.to_string().contains(expect), "{err}");
            assert!(err.to_string().contains("CAM.json"), "{err}");
        }
        let mut v = full.clone();
        v["t"] = serde_json::json!([1.0, 2.0]);
        let err = RgbdCameras::parse(&v.to_string(), "CAM.json").unwrap_err();
        assert!(
            err.to_string().contains("`t` must be an array of 3"),
            "{err}"
        );
        let mut v = full;
        v["depth"]["width"] = serde_json::json!(12.5);
        let err = RgbdCameras::parse(&v.to_string(), "CAM.json").unwrap_err();
        assert!(
            err.to_string()
                .contains("`depth.width` must be a positive integer"),
            "{err}"
        );
    }
}
