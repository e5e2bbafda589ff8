//! One MoSh run as `bodykit mosh` does it: a read C3D capture in; the body model its gender
//! setting picks (for `Auto`, the neutral fit's shape is classified and the gendered model
//! refitted); the AMASS-style npz, and optionally the report, an animated GLB and the fit's
//! preview PNG, out. Every output path is checked before the fit starts.

use std::ops::Range;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use bodykit_c3d::C3d;
use bodykit_smpl::export::{Axis, GltfDocument, GltfOptions, Motion, Up};
use bodykit_smpl::{Betas, Gender, Model};
use glam::DVec3;

use crate::fit_preview::fit_sheet;
use crate::gender::GenderClassifier;
use crate::input::{self, Input};
use crate::layout_choice;
use crate::markerset_default;
use crate::output::{self, npz_bytes, Assumed, Report};
use crate::pipeline::{self, MoshOptions, MoshResult};
use crate::prior::PosePrior;
use crate::stage1::Stage1Options;
use crate::MoshError;

/// Bodies of each gender the classifier of [`GenderChoice::Auto`] trains on, and its seed.
const CLASSIFIER_SAMPLES: (usize, u64) = (2000, 0);

/// Which gendered built-in model to fit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum GenderChoice {
    /// Fit the neutral model, classify its shape, refit the female or male model.
    Auto,
    /// This one.
    Given(Gender),
}

impl FromStr for GenderChoice {
    type Err = String;

    /// `auto`, `female`, `male` or `neutral`.
    fn from_str(s: &str) -> Result<GenderChoice, String> {
        match s {
            "auto" => Ok(GenderChoice::Auto),
            _ => Gender::parse(s)
                .map(GenderChoice::Given)
                .ok_or_else(|| format!("gender {s:?}: expected auto, female, male or neutral")),
        }
    }
}

/// What to fit and where to write it.
pub struct Job {
    /// Marker layout name or path ([`markerset_default::layout_on`]); `None`: the built-in one
    /// matching the capture's labels best ([`layout_choice::choose`]).
    pub markerset: Option<String>,
    /// Body model: `default` (gendered by `gender`) or a model file.
    pub model: String,
    /// Gender of the built-in model; ignored for a model file.
    pub gender: GenderChoice,
    /// Frames to fit, `None` for all.
    pub frames: Option<Range<usize>>,
    /// Labels not fitted, only measured.
    pub holdout: Vec<String>,
    /// Stage I and II options.
    pub options: MoshOptions,
    /// Up axis of the capture's world, for the GLB (turned to +y) and the preview.
    pub up: Up,
    /// The AMASS-style npz.
    pub npz: PathBuf,
    /// The JSON report, if wanted.
    pub report: Option<PathBuf>,
    /// The animated GLB, if wanted.
    pub glb: Option<PathBuf>,
    /// The preview PNG ([`fit_sheet`]), if wanted.
    pub png: Option<PathBuf>,
}

/// A fit: the model it used, the result, and the gender it names (`female (auto)`, ...).
pub struct Fitted {
    /// The model fitted.
    pub model: Model,
    /// Shape, poses and markers.
    pub result: MoshResult,
    /// Gender of `model`, with `(auto)` when classified.
    pub gender: String,
}

impl Job {
    /// Fits `c3d` and writes the outputs; `log` receives progress lines. Returns the report.
    pub fn run(&self, c3d: &C3d, log: &mut dyn FnMut(&str)) -> Result<Report, MoshError> {
        Ok(self.run_fitted(c3d, log)?.1)
    }

    /// [`Job::run`], also returning the fit.
    pub fn run_fitted(
        &self,
        c3d: &C3d,
        log: &mut dyn FnMut(&str),
    ) -> Result<(Fitted, Report), MoshError> {
        let points = &c3d.points;
        let frames = self.frames.clone().unwrap_or(0..points.n_frames);
        let (inp, assumed) = read_input(
            points,
            self.markerset.as_deref(),
            &self.model,
            &self.holdout,
            frames,
            &self.options.stage1,
            log,
        )?;
        log(&format!(
            "{} frames at {} Hz, {} markers fitted, {} held out, {} labels ignored",
            inp.fit.num_frames(),
            points.rate,
            inp.fit.labels.len(),
            inp.heldout.as_ref().map_or(0, |h| h.labels.len()),
            inp.ignored.len()
        ));
        let outputs = [
            Some(&self.npz),
            self.report.as_ref(),
            self.glb.as_ref(),
            self.png.as_ref(),
        ];
        for path in outputs.into_iter().flatten() {
            bodykit_io::atomic::check_writable(path)?;
        }
        let fitted = fit_gendered(&self.model, self.gender, &inp, &self.options, log)?;
        let (model, result) = (&fitted.model, &fitted.result);

        let gender_name = fitted.gender.split(' ').next().unwrap_or("neutral");
        let arrays = output::amass_arrays(result, &inp.fit, gender_name, points.rate);
        bodykit_io::atomic::write_bytes(&self.npz, &npz_bytes(&arrays)?)?;
        let report = output::report(
            result,
            &inp.fit,
            inp.heldout.as_ref(),
            inp.ignored.clone(),
            fitted.gender.clone(),
        )
        .assuming(assumed);
        if let Some(path) = &self.report {
            bodykit_io::atomic::write_bytes(path, report.to_json().as_bytes())?;
        }
        let views = ViewPaths {
            up: self.up,
            glb: self.glb.as_deref(),
            png: self.png.as_deref(),
        };
        write_views(c3d, &inp, model, result, &views, log)?;
        Ok((fitted, report))
    }
}

/// Where a fit's views go: the animated GLB and the preview PNG, each if wanted, and the
/// capture's up axis they turn upright.
pub struct ViewPaths<'a> {
    /// Up axis of the capture's world.
    pub up: Up,
    /// The animated GLB, if wanted.
    pub glb: Option<&'a Path>,
    /// The preview PNG ([`fit_sheet`]), if wanted.
    pub png: Option<&'a Path>,
}

/// Writes the views `views` asks for of the fit `result` of `inp` (read from `c3d`), both
/// with the capture's up axis as vertical; nothing when it asks for none.
pub fn write_views(
    c3d: &C3d,
    inp: &Input,
    model: &Model,
    result: &MoshResult,
    views: &ViewPaths,
    log: &mut dyn FnMut(&str),
) -> Result<(), MoshError> {
    if views.glb.is_none() && views.png.is_none() {
        return Ok(());
    }
    let frames = 0..inp.fit.num_frames();
    let poses: Vec<f64> = (frames.clone())
        .flat_map(|t| {
            result
                .fit_or_nearest(t)
                .map(|f| f.pose.clone())
                .unwrap_or_default()
        })
        .collect();
    let trans: Vec<DVec3> = frames
        .filter_map(|t| result.fit_or_nearest(t).map(|f| f.trans))
        .collect();
    let motion = Motion {
        betas: &result.shape.betas,
        poses: &poses,
        trans: &trans,
        fps: c3d.points.rate,
    };
    let (up, how) = views.up.resolve(screen_up(c3d), model, &motion)?;
    log(&format!(
        "capture up axis {up} ({how}): glTF turned to +y, preview panels upright"
    ));
    if let Some(path) = views.glb {
        let options = GltfOptions {
            up,
            ..GltfOptions::default()
        };
        GltfDocument::animated(model, &motion, &options)?.write(path)?;
    }
    if let (Some(path), Some(sheet)) = (views.png, fit_sheet(model, result, inp, up)?) {
        sheet.save_png(path)?;
    }
    Ok(())
}

/// A capture's MoSh input: its `points` (frames `frames`) under the layout `markerset` names
/// (a set placed on `model`, or a file), or with none the layout inferred from the capture
/// ([`layout_choice::infer`], stage I `options`; logged). Returns what was assumed with it.
pub fn read_input(
    points: &bodykit_c3d::Points,
    markerset: Option<&str>,
    model: &str,
    holdout: &[String],
    frames: Range<usize>,
    options: &Stage1Options,
    log: &mut dyn FnMut(&str),
) -> Result<(Input, Assumed), MoshError> {
    let body_model = Model::load(model)?;
    let mut assumed = Assumed::default();
    let (layout_name, layout) = match markerset {
        // A set placed on a model is placed on the one named; gendered ones share its vertices.
        Some(name) => (
            name.to_string(),
            markerset_default::layout_on(&body_model, name)?,
        ),
        None => {
            let inferred = layout_choice::infer(
                &body_model,
                points,
                model != "default",
                frames.clone(),
                options,
            )?;
            log(&inferred.summary);
            assumed = Assumed {
                layout: inferred.summary,
                left_out: inferred.left_out,
            };
            (inferred.name, inferred.layout)
        }
    };
    let mut inp = input::from_points(points, &layout, &layout_name, holdout, frames)?;
    let label = |entry: &str| entry.split(" (").next().unwrap_or_default().to_string();
    inp.ignored
        .retain(|i| !(assumed.left_out.iter()).any(|l| label(l) == label(i)));
    inp.ignored.extend(assumed.left_out.iter().cloned());
    Ok((inp, assumed))
}

/// Fits `inp` with the model `model_name` names: a model file as it is, or the built-in model
/// of `gender`.
pub fn fit_gendered(
    model_name: &str,
    gender: GenderChoice,
    inp: &Input,
    options: &MoshOptions,
    log: &mut dyn FnMut(&str),
) -> Result<Fitted, MoshError> {
    let run = |model: &Model| {
        let prior = PosePrior::for_joints(model.num_joints());
        pipeline::run(model, &inp.fit, inp.heldout.as_ref(), &prior, options)
    };
    let (model, result, gender) = with_model(model_name, gender, run, |r| &r.shape.betas, log)?;
    Ok(Fitted {
        model,
        result,
        gender,
    })
}

/// Runs `fit` with the model `model_name` names (a model file, or the built-in model of
/// `gender`; for `Auto`, on the neutral model, whose shape `betas` of the result is classified,
/// then again on the gendered one). Returns the model, `fit`'s result on it and the gender's name.
pub fn with_model<T>(
    model_name: &str,
    gender: GenderChoice,
    fit: impl Fn(&Model) -> Result<T, MoshError>,
    betas: impl Fn(&T) -> &Betas,
    log: &mut dyn FnMut(&str),
) -> Result<(Model, T, String), MoshError> {
    if model_name != "default" {
        let model = Model::load(model_name)?;
        let gender = model.gender.as_str().to_string();
        let result = fit(&model)?;
        return Ok((model, result, gender));
    }
    match gender {
        GenderChoice::Given(g) => {
            let model = builtin(g)?;
            let result = fit(&model)?;
            Ok((model, result, g.as_str().to_string()))
        }
        GenderChoice::Auto => {
            let neutral = builtin(Gender::Neutral)?;
            let first = fit(&neutral)?;
            let (female, male) = (builtin(Gender::Female)?, builtin(Gender::Male)?);
            let (samples, seed) = CLASSIFIER_SAMPLES;
            let classifier = GenderClassifier::train(&neutral, &female, &male, samples, seed)?;
            let g = classifier.predict(betas(&first));
            let score = classifier.score(betas(&first));
            log(&format!("gender: {} (score {score:.2})", g.as_str()));
            let model = if g == Gender::Female { female } else { male };
            let result = fit(&model)?;
            Ok((model, result, format!("{} (auto)", g.as_str())))
        }
    }
}

/// The built-in model of gender `g`.
fn builtin(g: Gender) -> Result<Model, MoshError> {
    Ok(Model::load(builtin_name(g))?)
}

/// The name [`Model::load`] knows the built-in model of gender `g` by.
pub fn builtin_name(g: Gender) -> &'static str {
    match g {
        Gender::Female => "default-female",
        Gender::Male => "default-male",
        Gender::Neutral => "default",
    }
}

/// The capture's up axis as the file states it: POINT:Y_SCREEN, the world axis shown
/// vertically on the vendor's screen (`+Z` in Vicon files, `-Z` in Qualisys' Z-up ones),
/// when present and readable.
pub fn screen_up(c3d: &C3d) -> Option<Axis> {
    let text = c3d.parameters.get("POINT", "Y_SCREEN")?.strings()?;
    std::str::from_utf8(text.first()?).ok()?.parse().ok()
}
