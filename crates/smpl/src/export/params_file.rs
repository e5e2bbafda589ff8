//! A parameter file exported, as `bodykit export` does it: the whole sequence as a skinned,
//! animated glTF, or one posed frame as a static mesh (asked for, an OBJ/PLY output, or a file
//! of one frame). glTF is turned +Y up from the parameters' world ([`Up`]); OBJ/PLY keep that
//! world as it is.

use std::path::Path;

use super::{extension, write_mesh, Axis, ExportError, GltfDocument, GltfOptions, Motion, Up};
use crate::{Model, Params, Skinning};

/// Frame rate of an animation when neither [`ParamsExport::fps`] nor the file gives one.
pub const DEFAULT_FPS: f64 = 30.0;

/// How [`write_params`] exports a parameter file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParamsExport {
    /// Animation frame rate; `None`: the file's (`mocap_framerate`/`fps`), else [`DEFAULT_FPS`].
    pub fps: Option<f64>,
    /// Export only this frame (0-based), posed, as a static mesh; an OBJ/PLY output or a file
    /// of one frame exports one frame anyway (frame 0 unless given).
    pub frame: Option<usize>,
    /// Pose blend shapes as morph targets of an animated glTF.
    pub pose_correctives: bool,
    /// Up axis of the parameters' world, turned to glTF's +Y.
    pub up: Up,
}

impl Default for ParamsExport {
    fn default() -> Self {
        ParamsExport {
            fps: None,
            frame: None,
            pose_correctives: true,
            up: Up::Auto,
        }
    }
}

/// What [`write_params`] wrote.
#[derive(Debug, Clone)]
pub enum Exported {
    /// The whole sequence as a skinned, animated glTF.
    Animated {
        /// The document written (boxed: it is large beside the other variant).
        doc: Box<GltfDocument>,
        /// Number of frames.
        frames: usize,
        /// Frame rate of the animation.
        fps: f64,
        /// The world's up axis, turned to +Y, and how it was found ([`Up::resolve`]).
        up: (Axis, &'static str),
    },
    /// One posed frame as a static mesh.
    Frame {
        /// The frame (0-based).
        frame: usize,
        /// Number of vertices.
        vertices: usize,
        /// For glTF, the world's up axis turned to +Y and how it was found; `None` for OBJ/PLY.
        up: Option<(Axis, &'static str)>,
    },
}

/// Exports the bodies of `params` posed by `model` to `path` (`.glb`, `.gltf`, `.obj` or
/// `.ply`, by its extension) as `options` says.
pub fn write_params(
    model: &Model,
    params: &Params,
    path: &Path,
    options: &ParamsExport,
) -> Result<Exported, ExportError> {
    let frames = params.num_bodies();
    if frames == 0 {
        return Err(ExportError::params(params, "no frames to export"));
    }
    let ext = extension(path);
    if options.frame.is_some() || matches!(ext.as_str(), "obj" | "ply") || frames == 1 {
        let frame = options.frame.unwrap_or(0);
        return write_frame(model, params, path, frame, options.up, &ext);
    }
    if !matches!(ext.as_str(), "glb" | "gltf") {
        return Err(ExportError::UnknownFormat(path.to_path_buf()));
    }
    let first = params.body(0, model)?;
    let mut poses = Vec::with_capacity(frames * 3 * model.num_joints());
    for t in 0..frames {
        let body = params.body(t, model)?;
        if body.betas != first.betas {
            return Err(ExportError::params(
                params,
                format!(
                    "betas of frame {t} differ from frame 0, but an animated glTF holds one \
                     subject; export single frames with `frame`"
                ),
            ));
        }
        poses.extend_from_slice(&body.pose);
    }
    let fps = options.fps.or(params.framerate).unwrap_or(DEFAULT_FPS);
    let motion = Motion {
        betas: &first.betas,
        poses: &poses,
        trans: &params.trans,
        fps,
    };
    let up = resolve_up(options.up, model, &motion)?;
    let gltf = GltfOptions {
        pose_correctives: options.pose_correctives,
        up: up.0,
    };
    let doc = GltfDocument::animated(model, &motion, &gltf)?;
    doc.write(path).map_err(|e| ExportError::writing(path, e))?;
    Ok(Exported::Animated {
        doc: Box::new(doc),
        frames,
        fps,
        up,
    })
}

/// Writes frame `frame` of `params`, posed by the forward pass (LBS), as a static mesh in the
/// format of extension `ext`: glTF turned +Y up from the world's axis `up`, OBJ/PLY as they are.
fn write_frame(
    model: &Model,
    params: &Params,
    path: &Path,
    frame: usize,
    up: Up,
    ext: &str,
) -> Result<Exported, ExportError> {
    let frames = params.num_bodies();
    if frame >= frames {
        return Err(ExportError::FrameRange {
            frame,
            file: params.source.clone(),
            frames,
        });
    }
    let body = params.body(frame, model)?;
    let trans = &params.trans[frame..frame + 1];
    let posed = model.forward(&body, Skinning::Lbs)?;
    let up = match ext {
        "glb" | "gltf" => {
            let motion = Motion {
                betas: &body.betas,
                poses: &body.pose,
                trans,
                fps: DEFAULT_FPS,
            };
            let up = resolve_up(up, model, &motion)?;
            GltfDocument::static_mesh(&posed.vertices, &model.faces, up.0)?
                .write(path)
                .map_err(|e| ExportError::writing(path, e))?;
            Some(up)
        }
        _ => {
            write_mesh(path, &posed.vertices, &model.faces)
                .map_err(|e| ExportError::writing(path, e))?;
            None
        }
    };
    Ok(Exported::Frame {
        frame,
        vertices: posed.vertices.len(),
        up,
    })
}

/// The axis `up` names for `motion` (a parameter file has no capture's screen axis).
fn resolve_up(up: Up, model: &Model, motion: &Motion) -> Result<(Axis, &'static str), ExportError> {
    up.resolve(None, model, motion)
        .map_err(|e| ExportError::UpAxis(Box::new(e)))
}
