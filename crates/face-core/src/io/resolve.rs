//! A views file's cameras made concrete: as the file gives them, or, for
//! the `estimate` camera, estimated from the marks ([`crate::calibrate`])
//! with focal guesses from the file or the photos' EXIF data.
use crate::adapt::Views;
use crate::calibrate::{
    CameraGuess, EstimateError, EstimateInput, EstimateOptions, RigEstimate, estimate_rig,
};
use crate::model::Model;

use super::exif::focal_from_exif;
use super::views::{CameraSpec, Units, ViewsFile};

/// Where a focal length guess came from.
#[derive(Clone, Debug, PartialEq)]
pub enum GuessFrom {
    /// No guess: the focal length came from the marks alone.
    None,
    /// The views file's `focal_px`.
    ViewsFile,
    /// The photo's EXIF data (what it held, in words).
    Exif(String),
}

impl std::fmt::Display for GuessFrom {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            GuessFrom::None => f.write_str("none: estimated from the marks alone"),
            GuessFrom::ViewsFile => f.write_str("the views file"),
            GuessFrom::Exif(what) => f.write_str(what),
        }
    }
}

/// Estimated cameras and what they started from.
#[derive(Clone, Debug, PartialEq)]
pub struct Estimated {
    /// The estimate.
    pub estimate: RigEstimate,
    /// Per view, the focal guess (pixels) and where it came from.
    pub guesses: [(Option<f64>, GuessFrom); 2],
}

/// The views with their cameras, and the estimate where there was one.
#[derive(Clone, Debug)]
pub struct Resolved {
    /// The marks and the cameras the adaptation runs on.
    pub views: Views,
    /// The estimate, for an `estimate` views file.
    pub estimated: Option<Estimated>,
}

/// The focal guesses of an `estimate` views file: its own `focal_px`, else
/// the photo's EXIF.
pub fn focal_guesses(file: &ViewsFile) -> [(Option<f64>, GuessFrom); 2] {
    std::array::from_fn(|v| {
        let given = match &file.camera {
            CameraSpec::Estimate(e) => e.focal_px[v],
            _ => None,
        };
        if given.is_some() {
            return (given, GuessFrom::ViewsFile);
        }
        let exif = file.images[v]
            .as_deref()
            .zip(file.sizes[v])
            .and_then(|(path, size)| focal_from_exif(path, size));
        match exif {
            Some(e) => (Some(e.focal_px), GuessFrom::Exif(e.source)),
            None => (None, GuessFrom::None),
        }
    })
}

/// The cameras of `file` for `model` (whose mesh is in `model_units`).
pub fn resolve(
    file: &ViewsFile,
    model: &Model,
    model_units: Units,
    options: &EstimateOptions,
) -> Result<Resolved, EstimateError> {
    let CameraSpec::Estimate(spec) = &file.camera else {
        let views = file.views().ok_or(EstimateError::NoSolution)?;
        return Ok(Resolved {
            views,
            estimated: None,
        });
    };
    let guesses = focal_guesses(file);
    let cameras: [CameraGuess; 2] = std::array::from_fn(|v| CameraGuess {
        size_px: file.sizes[v].unwrap_or([0, 0]),
        focal_px: guesses[v].0,
        locked: spec.locked[v] && guesses[v].1 == GuessFrom::ViewsFile,
    });
    let input = EstimateInput {
        marks: [&file.points[0], &file.points[1]],
        mark_sd_px: [&file.point_sd[0], &file.point_sd[1]],
        landmarks: [&file.landmarks[0], &file.landmarks[1]],
        cameras,
        side: file.side,
        known_length: spec.known_length.clone(),
        rig_per_model: model_units.metres() / file.units.metres(),
    };
    let estimate = estimate_rig(model, &input, options)?;
    Ok(Resolved {
        views: file.views_with(estimate.rig),
        estimated: Some(Estimated { estimate, guesses }),
    })
}
