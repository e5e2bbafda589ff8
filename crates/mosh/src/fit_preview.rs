//! The preview of a MoSh fit (Fig 3-10): the fitted body at three frames with observed (green
//! balls) and simulated (red rings) markers, each panel captioned with its frame and that
//! frame's mean marker errors, the capture's up axis vertical so the floor stays level.

use bodykit_dr::image::Image;
use bodykit_smpl::export::Axis;
use bodykit_smpl::{Model, Skinning};
use glam::{DQuat, DVec3};

use crate::energy::Frame;
use crate::input::Input;
use crate::pipeline::{marker_errors, MoshResult};
use crate::preview::{Marker, Panel, Sheet};
use crate::stage2::FrameFit;
use crate::MoshError;

/// Height of the sheet's panels in pixels.
const HEIGHT: usize = 700;

/// The sheet for `result` of `model` on `inp` with `up` vertical; `None` when no frame fitted.
pub fn fit_sheet(
    model: &Model,
    result: &MoshResult,
    inp: &Input,
    up: Axis,
) -> Result<Option<Image>, MoshError> {
    let fitted: Vec<(usize, &FrameFit)> = (result.fits.iter().enumerate())
        .filter_map(|(t, f)| f.as_ref().map(|f| (t, f)))
        .collect();
    // The fitted frames nearest to the quarters of the sequence.
    let mut frames: Vec<(usize, &FrameFit)> = [1, 2, 3]
        .iter()
        .filter_map(|q| {
            let t = q * inp.fit.num_frames() / 4;
            fitted.iter().copied().min_by_key(|(s, _)| s.abs_diff(t))
        })
        .collect();
    frames.dedup_by_key(|(t, _)| *t);
    let up = up.vector();
    let mut posed = Vec::new();
    for &(_, f) in &frames {
        let out = model.forward(&result.frame_body(f), Skinning::Lbs)?;
        posed.push(out.vertices);
    }
    let panels: Vec<Panel> = frames
        .iter()
        .zip(posed)
        .map(|(&(t, f), vertices)| {
            let forward = facing_viewer(&f.pose, up);
            let observed = &inp.fit.frames[t];
            let mut markers: Vec<Marker> = observed
                .iter()
                .flatten()
                .map(|&o| Marker::observed(o))
                .collect();
            markers.extend(f.simulated.iter().map(|&p| Marker::simulated(p)));
            let mut caption = format!(
                "frame {}\nobserved {}",
                inp.first_frame + t,
                error_cm(&f.simulated, observed)
            );
            if let Some(h) = &inp.heldout {
                let sim = result.heldout_sim.get(t).map_or(&[][..], Vec::as_slice);
                caption += &format!("\nheld-out {}", error_cm(sim, &h.frames[t]));
            }
            Panel {
                vertices,
                faces: &model.faces,
                markers,
                up,
                forward,
                caption,
            }
        })
        .collect();
    if panels.is_empty() {
        return Ok(None);
    }
    let legend = [
        (Marker::observed(DVec3::ZERO), "observed"),
        (Marker::simulated(DVec3::ZERO), "simulated"),
    ];
    Ok(Some(Sheet::new(HEIGHT).draw(&panels, &legend)?))
}

/// The horizontal direction (across `up`) that the body of `pose` faces, so that a panel
/// viewed from it shows the body's front.
pub fn facing_viewer(pose: &[f64], up: DVec3) -> DVec3 {
    let facing = DQuat::from_scaled_axis(DVec3::from_slice(&pose[..3])) * DVec3::Z;
    (facing - up * facing.dot(up)).normalize_or(up.any_orthonormal_vector())
}

/// Mean distance of simulated markers `sim` from `observed` ones, as `1.23 cm` (`-` if none).
fn error_cm(sim: &[DVec3], observed: &Frame) -> String {
    marker_errors(&[sim.to_vec()], std::slice::from_ref(observed))
        .1
        .map_or("-".to_string(), |e| format!("{:.2} cm", 100.0 * e))
}
