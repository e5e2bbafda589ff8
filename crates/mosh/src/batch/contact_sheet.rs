//! The contact sheet: one thumbnail per trial in plan order, so that hundreds of fits can be
//! scanned at a glance. A done trial shows its fitted body at the middle frame with observed
//! (balls) and simulated (rings) markers, captioned with its subject, name and mean marker
//! error; any
//! other trial is a blank tile captioned with its status.

use bodykit_dr::image::Image;
use bodykit_io::npz::{expect_array, read_npz};
use bodykit_smpl::export::{Motion, Up};
use bodykit_smpl::{Betas, BodyParams, Model, Skinning};
use glam::DVec3;

use crate::batch::index::{Index, Status};
use crate::batch::plan::TrialId;
use crate::batch::shape_file::SubjectShape;
use crate::batch::work::Worker;
use crate::fit_preview::facing_viewer;
use crate::preview::{Marker, Panel, Sheet};
use crate::MoshError;

/// Height of a thumbnail's drawing area (pixels).
const THUMB: usize = 120;

/// Most trials on one sheet (about 1,700 × 3,300 pixels); larger batches get several pages.
pub const PAGE: usize = 500;

/// Page `page` of the contact sheet of `index` (as read from `worker`'s output): trials
/// `page * PAGE ..`; `None` past the last page.
pub fn contact_sheet(
    worker: &Worker,
    index: &Index,
    page: usize,
) -> Result<Option<Image>, MoshError> {
    let all = worker.plan.trial_ids();
    let first = page * PAGE;
    if first >= all.len() {
        return Ok(None);
    }
    let ids = &all[first..all.len().min(first + PAGE)];
    let sheet = Sheet::new(THUMB);
    let mut models: Vec<Option<Model>> = vec![None; worker.plan.subjects.len()];
    let mut tiles = Vec::with_capacity(ids.len());
    for (&id, entry) in ids.iter().zip(&index.trials[first..]) {
        let subject = &worker.plan.subjects[id.0].name;
        let subject = subject.rsplit('/').next().unwrap_or(subject);
        let name = format!(
            "{subject}\n{}",
            worker.plan.subjects[id.0].trials[id.1].name
        );
        let tile = match entry.status {
            Status::Done => {
                if models[id.0].is_none() {
                    models[id.0] =
                        Some(SubjectShape::load(&worker.files.shape(worker.plan, id.0, "npz"))?.1);
                }
                let model = models[id.0].as_ref().expect("loaded above");
                let caption = format!(
                    "{name}\n{:.2} cm",
                    entry.observed_error_cm.unwrap_or(f64::NAN)
                );
                thumbnail(worker, id, model, &sheet, caption)?
            }
            status => {
                let caption = format!("{name}\n{status:?}").to_lowercase();
                blank(&sheet, caption)?
            }
        };
        tiles.push(tile);
    }
    let cols = (tiles.len() as f64).sqrt().ceil() as usize;
    let rows = tiles.len().div_ceil(cols);
    let (w, h) = (
        tiles[0].width,
        tiles.iter().map(|t| t.height).max().unwrap_or(0),
    );
    let mut out = Image::rgb(w * cols, h * rows, [1.0; 3]);
    for (i, tile) in tiles.iter().enumerate() {
        out.paste(tile, (i % cols) * w, (i / cols) * h);
    }
    Ok(Some(out))
}

/// A done trial's tile, from its `_stageii.npz`.
fn thumbnail(
    worker: &Worker,
    id: TrialId,
    model: &Model,
    sheet: &Sheet,
    caption: String,
) -> Result<Image, MoshError> {
    let path = worker.files.trial(worker.plan, id, "_stageii.npz");
    let file = path.display().to_string();
    let fields = read_npz(&path)?;
    let get = |key: &str| expect_array(&fields, &file, key);
    let (poses, trans, betas) = (get("poses")?, get("trans")?, get("betas")?);
    let (observed, simulated) = (get("marker_data")?, get("markers_sim")?);
    let (t, np) = match poses.shape[..] {
        [t, np] if t > 0 => (t, np),
        _ => {
            return Err(MoshError::Input(format!(
                "{file}: `poses` is empty or not (T, P)"
            )))
        }
    };
    let points = |a: &[f64]| a.chunks_exact(3).map(DVec3::from_slice).collect::<Vec<_>>();
    let trans = points(&trans.data);
    let betas: Betas = betas.data.iter().copied().collect();
    let motion = Motion {
        betas: &betas,
        poses: &poses.data,
        trans: &trans,
        fps: 1.0,
    };
    let up = Up::Auto.resolve(None, model, &motion)?.0.vector();
    let mid = t / 2;
    let pose = poses.data[mid * np..(mid + 1) * np].to_vec();
    let forward = facing_viewer(&pose, up);
    let body = BodyParams::new(betas, pose, trans[mid]);
    let vertices = model.forward(&body, Skinning::Lbs)?.vertices;
    let m = observed.data.len() / (3 * t);
    let frame = |a: &[f64]| points(&a[mid * 3 * m..(mid + 1) * 3 * m]);
    let mut markers: Vec<Marker> = (frame(&observed.data).into_iter())
        .filter(|p| p.is_finite())
        .map(Marker::observed)
        .collect();
    markers.extend(frame(&simulated.data).into_iter().map(Marker::simulated));
    let panel = Panel {
        vertices,
        faces: &model.faces,
        markers,
        up,
        forward,
        caption,
    };
    sheet.draw(&[panel], &[])
}

/// A tile with only a caption, as large as a thumbnail.
fn blank(sheet: &Sheet, caption: String) -> Result<Image, MoshError> {
    let mut tile = Image::rgb(
        sheet.panel_width,
        sheet.caption_height(3) + sheet.body_height,
        [0.85; 3],
    );
    let (s, right) = (sheet.text_scale, tile.width);
    for (i, line) in caption.lines().enumerate() {
        tile.text(
            (sheet.margin, sheet.margin + i * 10 * s),
            line,
            s,
            [0.2; 3],
            right,
        );
    }
    Ok(tile)
}
