//! Both cameras from the marks alone: two photos of unknown lens, distance
//! and angle, calibrated against the model's identity prior.
//!
//! Unknowns: the head's pose in each camera (`R_v`, `t_v`), both focal
//! lengths (`f_v`, principal points at the image centres) and the weights
//! `w` of the shape modes. A mark `m` of feature `i` in view `v` is
//! explained by the projection of `R_v (n_i + B_i w) + t_v`; the estimate
//! minimises
//!
//! `sum rho |pi_v(...) - m|^2 / sd^2 + |w|^2 + sum_v (ln f_v - ln g_v)^2 / sd_g^2`
//!
//! by Levenberg-Marquardt with the exact Jacobian. `sd` is a mark's
//! uncertainty: the marking noise and the model's own error at the point
//! (`point_sd` of the head's size, projected at its depth) in quadrature;
//! `rho` are Cauchy weights (IRLS, from the start on) so that one misplaced
//! mark pulls little, the user's own corrections of found points too.
//! `g_v` is the focal guess (EXIF or typed) with `sd_g` = 5 %, or, without
//! one, the image diagonal (a 43 mm lens) with `sd_g` = 0.5, the spread of
//! the lenses that take portraits. The head is metric (the model's units),
//! so the distance between the cameras follows from the prior's size of a
//! head, or from a known length on the face.
//!
//! The start is what keeps it out of wrong minima: each view is first posed
//! on its own with the mean head from several focal lengths, the pairs are
//! refined jointly with the mean head, and the best of those is refined
//! with the modes. The rig it yields is in the frontal camera's frame
//! (origin at its centre, `x` along the image columns, `y` along the rows,
//! `z` forward).
use std::collections::BTreeMap;

mod problem;
mod start;
mod summary;

use nalgebra::{Matrix3, Point2, Point3, Vector3};

use crate::adapt::VertexMark;
use crate::camera::{ProfileSide, Rig, View};
use crate::model::Model;
use problem::{Mark, PER_VIEW, Params, Problem, minimise, rebase, robust_weights};
use summary::summarise;

/// What is known of one photo's camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraGuess {
    /// Image width and height, pixels (the principal point is the centre).
    pub size_px: [u32; 2],
    /// A guess of the focal length in pixels (EXIF or typed), if any.
    pub focal_px: Option<f64>,
    /// Hold the focal length at the guess instead of estimating it.
    pub locked: bool,
}

impl CameraGuess {
    fn centre(&self) -> [f64; 2] {
        [self.size_px[0] as f64 / 2.0, self.size_px[1] as f64 / 2.0]
    }
    fn diagonal(&self) -> f64 {
        (self.size_px[0] as f64).hypot(self.size_px[1] as f64)
    }
}

/// A distance on the face that the user knows (a tape measure, an
/// optician's pupillary figure).
#[derive(Clone, Debug, PartialEq)]
pub struct KnownLength {
    /// The two features.
    pub between: [String; 2],
    /// Their true distance, rig units.
    pub length: f64,
}

/// No mark with a deviation of its own ([`EstimateInput::mark_sd_px`]).
pub const NO_OWN_SD: &BTreeMap<String, f64> = &BTreeMap::new();

/// What the estimate starts from.
#[derive(Clone, Debug, PartialEq)]
pub struct EstimateInput<'a> {
    /// Feature name -> pixel, frontal and profile photo.
    pub marks: [&'a BTreeMap<String, Point2<f64>>; 2],
    /// Feature name -> that mark's own standard deviation, pixels, where it
    /// is known (a found point's, from its measured error); the other marks
    /// have [`EstimateOptions::mark_sd_px`].
    pub mark_sd_px: [&'a BTreeMap<String, f64>; 2],
    /// Points of each photo (front, profile) tied to vertices
    /// ([`crate::adapt::Views::landmarks`]).
    pub landmarks: [&'a [VertexMark]; 2],
    /// The two cameras as far as they are known.
    pub cameras: [CameraGuess; 2],
    /// Which side the profile photo shows.
    pub side: ProfileSide,
    /// A known length, if any.
    pub known_length: Option<KnownLength>,
    /// Rig units per model unit (e.g. 10 for a model in cm and a rig in mm).
    pub rig_per_model: f64,
}

/// Settings of the estimate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EstimateOptions {
    /// Standard deviation of a mark whose input gives none, pixels.
    pub mark_sd_px: f64,
    /// A frontal landmark's standard deviation here, in units of its own
    /// ([`VertexMark::sd_px`]; the profile's, its ear alone, keeps its
    /// own). A detector's errors are shared by
    /// neighbouring landmarks (a bias of the whole face, not independent
    /// noise), and the cameras depend on the face as a whole: 3 counts the
    /// 468 landmarks as about 50 independent marks. Measured on 24
    /// held-out rendered people (`xtask heads`, EXIF / no EXIF): 1 gave
    /// 1.98 / 1.98 mm with the front focal length a median 3.7 / 39 % off,
    /// 3 gave 1.95 / 2.01 mm and 2.8 / 33 % (without the landmarks
    /// 2.8 / 29 %), 10 gave 2.04 / 2.01 mm.
    pub landmark_sd_scale: f64,
    /// The model's error at a point, as a fraction of the head's size (as
    /// [`crate::prior::PriorOptions::point_sd`]).
    pub point_sd: f64,
    /// Standard deviation of `ln f` about a guess (0.1: a guess good to 10 %).
    pub guess_sd: f64,
    /// Standard deviation of `ln f` where there is no guess, about the
    /// image diagonal (a 43 mm lens): the spread of the lenses people take
    /// portraits with (0.5: 26 to 71 mm within one standard deviation).
    /// Measured: 0.5 keeps the worst focal error of 60 people at 40 %
    /// where 1.0 gave 55 %, at the same shape error (docs/accuracy.md).
    pub free_focal_sd: f64,
    /// Use at most this many modes.
    pub max_modes: usize,
    /// Cauchy constant of the robust loss, in units of the robust scale.
    pub cauchy_k: f64,
    /// Cap on reweighting rounds.
    pub max_rounds: usize,
    /// How many of the best starts (posed with the mean head) are refined
    /// with the modes.
    pub refined_starts: usize,
}

impl Default for EstimateOptions {
    fn default() -> Self {
        EstimateOptions {
            mark_sd_px: crate::adapt::MARK_SD_PX,
            landmark_sd_scale: 3.0,
            point_sd: 0.008,
            guess_sd: 0.05,
            free_focal_sd: 0.5,
            max_modes: usize::MAX,
            cauchy_k: 3.0,
            max_rounds: 4,
            refined_starts: 1,
        }
    }
}

/// Where the head's size came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SizeSource {
    /// From a known length between two features.
    KnownLength,
    /// From the population of the model's shape modes alone.
    Prior,
}

/// One camera as estimated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraEstimate {
    /// Focal length, pixels.
    pub focal_px: f64,
    /// Its standard deviation, pixels.
    pub focal_sd_px: f64,
    /// Distance from the projection centre to the head's centre (the
    /// centroid of the feature nodes), rig units.
    pub distance: f64,
    /// Its standard deviation, rig units.
    pub distance_sd: f64,
    /// RMS reprojection error of the fitted head's nodes, pixels.
    pub rms_px: f64,
    /// Marks used.
    pub marks: usize,
}

/// Something to know about an estimate.
#[derive(Clone, Debug, PartialEq)]
pub enum EstimateWarning {
    /// No known length: the size is the population's, this uncertain.
    SizeFromPrior {
        /// Standard deviation of the size, as a fraction.
        sd: f64,
    },
    /// A focal length is poorly determined by the marks.
    UncertainFocal {
        /// The view.
        view: View,
        /// Its standard deviation as a fraction.
        sd: f64,
    },
    /// The views are less than 45 degrees apart: depth is poorly measured.
    NarrowViews {
        /// The angle between them, degrees.
        degrees: f64,
    },
    /// The angle between the views is poorly determined by the marks
    /// (the profile's marks nearly all on the face's midline, which leaves
    /// the side camera's turn to perspective alone).
    UncertainTurn {
        /// Its standard deviation, degrees.
        sd_deg: f64,
    },
    /// The known length makes the head far larger or smaller than the
    /// marks' shape says a head of its kind is.
    ImplausibleLength {
        /// The head's size by the known length over its size by the shape.
        size: f64,
    },
    /// Only one photo has marks: the other camera is a nominal one (at
    /// right angles, as far), and the head's depth comes from the identity
    /// prior alone: a guess.
    OneView {
        /// The photo that has marks.
        seen: View,
    },
    /// The marks contradict a focal guess: it was not used.
    FocalContradictsGuess {
        /// The view.
        view: View,
        /// The guess, pixels.
        guess: f64,
        /// About where the marks put it, pixels.
        estimate: f64,
    },
}

impl std::fmt::Display for EstimateWarning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            EstimateWarning::OneView { seen } => write!(
                f,
                "only the {seen} photo has points: the head's depth is a guess from the identity prior (add the other photo to measure it)"
            ),
            EstimateWarning::SizeFromPrior { sd } => write!(
                f,
                "the head's size comes from the population prior alone (uncertain by about {:.0} %): give a known length for a metric head",
                100.0 * sd
            ),
            EstimateWarning::UncertainFocal { view, sd } => write!(
                f,
                "the {view} photo's focal length is poorly determined by the marks (uncertain by {:.0} %): give it from EXIF or the phone's lens",
                100.0 * sd
            ),
            EstimateWarning::NarrowViews { degrees } => write!(
                f,
                "the photos are only {degrees:.0} degrees apart: the depth of the face is poorly measured (a side view near 90 degrees is best)"
            ),
            EstimateWarning::UncertainTurn { sd_deg } => write!(
                f,
                "the angle between the photos is poorly determined by the points (uncertain by {sd_deg:.0} degrees): place points off the face's midline in the profile (the eye's outer corner, the brow's outer end, the jaw's angle, the back of the head)"
            ),
            EstimateWarning::ImplausibleLength { size } => write!(
                f,
                "the known length makes the head {:.0} % {} than its shape suggests, far outside the population: check the two features and the length (and its unit)",
                100.0 * (size - 1.0).abs(),
                if *size > 1.0 { "larger" } else { "smaller" }
            ),
            EstimateWarning::FocalContradictsGuess {
                view,
                guess,
                estimate,
            } => write!(
                f,
                "the {view} photo's marks contradict its focal guess of {guess:.0} px (they say about {estimate:.0} px), so the guess is not used: check it (a cropped photo keeps its lens's EXIF focal length) or the marks"
            ),
        }
    }
}

/// Why no estimate could be made.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum EstimateError {
    /// A view names a feature the model does not have.
    #[error("{view} view: unknown feature '{name}'")]
    UnknownFeature {
        /// The view.
        view: View,
        /// The name.
        name: String,
    },
    /// A mark or a number is NaN or infinite, or a size is zero.
    #[error("{0}")]
    Invalid(String),
    /// Too few marks in a view to pose its camera.
    #[error(
        "{view} view: {marks} features are marked; estimating its camera needs at least {need}"
    )]
    TooFewPoints {
        /// The view.
        view: View,
        /// Marks in it.
        marks: usize,
        /// Marks needed.
        need: usize,
    },
    /// The marks of a view lie nearly on one line.
    #[error("{view} view: the marks lie nearly on one line; mark features across the whole face")]
    Collinear {
        /// The view.
        view: View,
    },
    /// The two photos show the face from nearly the same direction.
    #[error(
        "the two photos are only {degrees:.0} degrees apart: they show the face from the same side; the profile photo must be taken from the side (60 to 120 degrees from the front)"
    )]
    SameSide {
        /// Angle between the views, degrees.
        degrees: f64,
    },
    /// A known length names a feature the model lacks, or is not positive.
    #[error("known_length: {0}")]
    KnownLength(String),
    /// No start converged to a head in front of both cameras.
    #[error(
        "the cameras could not be estimated: no start gave a head in front of both cameras (check that the marks are in the right photos)"
    )]
    NoSolution,
}

/// The estimate: a calibrated rig and how well it is known.
#[derive(Clone, Debug, PartialEq)]
pub struct RigEstimate {
    /// The cameras, in the frontal camera's frame, rig units.
    pub rig: Rig,
    /// Frontal and profile camera.
    pub cameras: [CameraEstimate; 2],
    /// Angle between the two views (the head's rotation from one camera to
    /// the other), degrees.
    pub angle_deg: f64,
    /// Its standard deviation, degrees.
    pub angle_sd_deg: f64,
    /// The head's size over the model's mean head's.
    pub size: f64,
    /// Its standard deviation as a fraction (0 with a known length).
    pub size_sd: f64,
    /// Where the size came from.
    pub size_from: SizeSource,
    /// The shape weights of the fitted head.
    pub weights: Vec<f64>,
    /// The fitted head's feature nodes, rig frame and units (one per model
    /// feature): where a one-photo adaptation takes its depth from.
    pub head: Vec<Point3<f64>>,
    /// Which photos had marks (one only: the other camera is nominal).
    pub seen: [bool; 2],
    /// Things to know.
    pub warnings: Vec<EstimateWarning>,
    /// The state a re-estimate starts from.
    pub state: EstimateState,
    /// Starts tried (1 for a warm start).
    pub starts: usize,
    /// LM iterations over all starts and rounds.
    pub iterations: usize,
}

impl RigEstimate {
    /// The fitted head's nodes where only one photo had marks: what
    /// [`crate::adapt::AdaptOptions::one_photo_head`] takes the depth from.
    pub fn one_photo_head(&self) -> Option<Vec<Point3<f64>>> {
        (self.seen != [true, true]).then(|| self.head.clone())
    }

    /// The angle between the views and the head's size, in words (what
    /// the CLI prints and the app shows).
    pub fn summary(&self) -> String {
        let size = if self.size_from == SizeSource::KnownLength {
            " (known length)".to_string()
        } else {
            format!(" ± {:.1} %", 100.0 * self.size_sd)
        };
        if self.seen != [true, true] {
            return format!(
                "one photo (depth from the prior), head size {:.3} of the mean head{size}",
                self.size
            );
        }
        format!(
            "views {:.1} ± {:.1} degrees apart, head size {:.3} of the mean head{size}",
            self.angle_deg, self.angle_sd_deg, self.size
        )
    }
}

/// The estimate's parameters, in model units: a re-estimate (during a
/// drag) starts from them.
#[derive(Clone, Debug, PartialEq)]
pub struct EstimateState {
    /// Per view, the head's rotation in the camera, model to camera.
    pub(super) rotation: [Matrix3<f64>; 2],
    /// Per view, the head's translation in the camera, model units.
    pub(super) translation: [Vector3<f64>; 2],
    /// Per view, `ln f`.
    pub(super) log_focal: [f64; 2],
    /// The mode weights.
    pub(super) weights: Vec<f64>,
}

/// Views closer than this show the face from the same side: refused.
pub const MIN_ANGLE_DEG: f64 = 20.0;

/// Estimates both cameras from scratch.
pub fn estimate_rig(
    model: &Model,
    input: &EstimateInput<'_>,
    options: &EstimateOptions,
) -> Result<RigEstimate, EstimateError> {
    solve(model, input, options, None)
}

/// Estimates both cameras again from an earlier estimate (the marks moved
/// a little, as during a drag): one refinement, no starts.
pub fn reestimate(
    model: &Model,
    input: &EstimateInput<'_>,
    options: &EstimateOptions,
    previous: &EstimateState,
) -> Result<RigEstimate, EstimateError> {
    solve(model, input, options, Some(previous))
}

fn check_input(
    model: &Model,
    input: &EstimateInput<'_>,
    options: &EstimateOptions,
) -> Result<Vec<Mark>, EstimateError> {
    let mut marks = Vec::new();
    let own_sd = |v: usize, name: &str| match input.mark_sd_px[v].get(name) {
        Some(&sd) if !(sd.is_finite() && sd > 0.0) => Err(EstimateError::Invalid(format!(
            "{} view: feature '{name}': its standard deviation must be a positive number of pixels, got {sd}",
            if v == 0 { View::Front } else { View::Profile }
        ))),
        sd => Ok(sd.copied()),
    };
    for (v, view) in [View::Front, View::Profile].into_iter().enumerate() {
        let guess = &input.cameras[v];
        if let Some(f) = guess.focal_px
            && !(f.is_finite() && f > 0.0)
        {
            return Err(EstimateError::Invalid(format!(
                "{view} view: the focal guess must be a positive number, got {f}"
            )));
        }
        for (name, px) in input.marks[v] {
            let i = model
                .feature_index(name)
                .ok_or_else(|| EstimateError::UnknownFeature {
                    view,
                    name: name.clone(),
                })?;
            if !(px.x.is_finite() && px.y.is_finite()) {
                return Err(EstimateError::Invalid(format!(
                    "{view} view: feature '{name}' has a non-finite coordinate"
                )));
            }
            let sd_px = own_sd(v, name)?;
            marks.push(Mark {
                view: v,
                node: i,
                px: *px,
                sd_px,
            });
        }
        let vertices = model.mesh.positions.len();
        // The landmarks' nodes follow the features', the front's first.
        let first = model.features.len() + if v == 0 { 0 } else { input.landmarks[0].len() };
        if let Some(bad) = crate::adapt::bad_landmark(view, input.landmarks[v], vertices) {
            return Err(EstimateError::Invalid(bad.to_string()));
        }
        for (j, l) in input.landmarks[v].iter().enumerate() {
            marks.push(Mark {
                view: v,
                node: first + j,
                px: l.px,
                sd_px: Some(
                    l.sd_px
                        * if v == 0 {
                            options.landmark_sd_scale
                        } else {
                            1.0
                        },
                ),
            });
        }
        let own: Vec<Point2<f64>> = marks.iter().filter(|m| m.view == v).map(|m| m.px).collect();
        const NEED: usize = 6;
        // One photo without marks: estimated from the other alone.
        let other = &input.marks[1 - v];
        if own.is_empty() && other.len() >= NEED {
            continue;
        }
        if own.len() < NEED {
            return Err(EstimateError::TooFewPoints {
                view,
                marks: own.len(),
                need: NEED,
            });
        }
        if flatness(&own) < 0.05 {
            return Err(EstimateError::Collinear { view });
        }
        if guess.size_px[0] == 0 || guess.size_px[1] == 0 {
            return Err(EstimateError::Invalid(format!(
                "{view} view: the image size is zero"
            )));
        }
    }
    if let Some(k) = &input.known_length {
        for name in &k.between {
            if model.feature_index(name).is_none() {
                return Err(EstimateError::KnownLength(format!(
                    "the model has no feature '{name}'"
                )));
            }
        }
        if k.between[0] == k.between[1] || !(k.length.is_finite() && k.length > 0.0) {
            return Err(EstimateError::KnownLength(
                "needs two different features and a positive length".into(),
            ));
        }
    }
    if !(input.rig_per_model.is_finite() && input.rig_per_model > 0.0) {
        return Err(EstimateError::Invalid(
            "rig units per model unit must be positive".into(),
        ));
    }
    Ok(marks)
}

/// The smaller over the larger spread of 2D points (0: on a line).
fn flatness(points: &[Point2<f64>]) -> f64 {
    let n = points.len() as f64;
    let c = points
        .iter()
        .map(|p| p.coords)
        .sum::<nalgebra::Vector2<f64>>()
        / n;
    let cov = points
        .iter()
        .map(|p| (p.coords - c) * (p.coords - c).transpose())
        .sum::<nalgebra::Matrix2<f64>>();
    let e = cov.symmetric_eigenvalues();
    let (lo, hi) = (e.min().max(0.0), e.max());
    if hi <= 0.0 { 0.0 } else { (lo / hi).sqrt() }
}

/// The estimate; where the marks contradict a focal guess, again without
/// that guess (a cropped photo keeps its EXIF focal length but not its
/// diagonal), with the warning kept.
///
/// Every mark is weighed by how well the others bear it, the user's own
/// corrections of found points too: the cameras belong to the whole photo,
/// and the adaptation then follows a correction however far (through the
/// identity prior and the parts, which hold it as given). Held as given
/// here as well, one frontal point of the phone example moved 600 px put
/// the front camera 12.5 cm from the head instead of 28 and made the head
/// 0.65 of the mean one; moved 150 px, 5 of 28 had thrown a true EXIF focal
/// length away as contradicted.
fn solve(
    model: &Model,
    input: &EstimateInput<'_>,
    options: &EstimateOptions,
    warm: Option<&EstimateState>,
) -> Result<RigEstimate, EstimateError> {
    let first = solve_once(model, input, options, warm)?;
    let contradicted: Vec<EstimateWarning> = first
        .warnings
        .iter()
        .filter(|w| matches!(w, EstimateWarning::FocalContradictsGuess { .. }))
        .cloned()
        .collect();
    if contradicted.is_empty() {
        return Ok(first);
    }
    let mut without = input.clone();
    for w in &contradicted {
        if let EstimateWarning::FocalContradictsGuess { view, .. } = w {
            without.cameras[usize::from(*view == View::Profile)].focal_px = None;
        }
    }
    let mut second = solve_once(model, &without, options, None)?;
    second.warnings.splice(0..0, contradicted);
    Ok(second)
}

/// The parameters the estimate changes: all but a locked focal length and
/// the camera of a view without marks (nominal, held).
fn free_params(problem: &Problem<'_>, input: &EstimateInput<'_>) -> Vec<bool> {
    let mut free = vec![true; 2 * PER_VIEW + problem.modes];
    let seen = problem.seen();
    for v in 0..2 {
        free[PER_VIEW * v + 6] = !input.cameras[v].locked || input.cameras[v].focal_px.is_none();
        if !seen[v] {
            free[PER_VIEW * v..PER_VIEW * (v + 1)].fill(false);
        }
    }
    free
}

fn solve_once(
    model: &Model,
    input: &EstimateInput<'_>,
    options: &EstimateOptions,
    warm: Option<&EstimateState>,
) -> Result<RigEstimate, EstimateError> {
    let marks = check_input(model, input, options)?;
    let all_modes = model.modes().map_or(0, |m| m.count());
    let modes = all_modes.min(options.max_modes);
    let ids: Vec<usize> = (0..model.features.len()).collect();
    let vertices: Vec<u32> = (input.landmarks.iter().flat_map(|l| l.iter()))
        .map(|l| l.vertex)
        .collect();
    let nodes: Vec<Point3<f64>> = (ids.iter().map(|&i| model.node(i)))
        .chain(vertices.iter().map(|&v| model.mesh.positions[v as usize]))
        .collect();
    let mut blocks = model.node_blocks(&ids, modes);
    blocks.extend(model.vertex_blocks(&vertices, modes));
    let focal_prior: [(f64, f64); 2] = std::array::from_fn(|v| {
        let g = &input.cameras[v];
        match g.focal_px {
            Some(f) => (f.ln(), options.guess_sd),
            None => (g.diagonal().ln(), options.free_focal_sd),
        }
    });
    let problem = Problem {
        nodes,
        features: ids.len(),
        blocks,
        modes,
        marks,
        centres: [input.cameras[0].centre(), input.cameras[1].centre()],
        focal_prior,
        options,
        point_sd: options.point_sd * model.size(),
    };
    let free = free_params(&problem, input);
    let seen = problem.seen();
    let (candidates, starts, mut iterations) = match warm {
        Some(state) => (vec![Params::from_state(state, modes)], 1, 0),
        None => start::start(&problem, input)?,
    };
    // The best few starts refined with the modes, each mark weighed by its
    // residual where the start leaves it (so that one far off the others,
    // a slip or a point dragged across the face, does not bend the head and
    // the cameras to it before the robust rounds can tell it); the lowest
    // cost wins.
    let mut best: Option<(f64, Params)> = None;
    for mut p in candidates.into_iter().take(options.refined_starts.max(1)) {
        rebase(&mut p);
        let sds = problem.mark_sds(&p);
        let rho = robust_weights(&problem, &p, options);
        let Some((cost, its)) = minimise(&problem, &mut p, &free, &sds, &rho, 100) else {
            continue;
        };
        iterations += its;
        if best.as_ref().is_none_or(|(c, _)| cost < *c) {
            best = Some((cost, p));
        }
    }
    let (_, mut params) = best.ok_or(EstimateError::NoSolution)?;
    rebase(&mut params);
    let mut rho = robust_weights(&problem, &params, options);
    for _ in 0..options.max_rounds.max(1) {
        let sds = problem.mark_sds(&params);
        let (_, its) = minimise(&problem, &mut params, &free, &sds, &rho, 100)
            .ok_or(EstimateError::NoSolution)?;
        iterations += its;
        rebase(&mut params);
        let new_rho = robust_weights(&problem, &params, options);
        let change = new_rho
            .iter()
            .zip(&rho)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        rho = new_rho;
        if change < 0.05 {
            break;
        }
    }
    let estimate = summarise(model, input, &problem, &params, &rho, starts, iterations);
    if seen == [true, true] && estimate.angle_deg < MIN_ANGLE_DEG {
        return Err(EstimateError::SameSide {
            degrees: estimate.angle_deg,
        });
    }
    Ok(estimate)
}
