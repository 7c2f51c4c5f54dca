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
//! `rho` are Cauchy weights (IRLS) so that one misplaced mark pulls little.
//! `g_v` is the focal guess (EXIF or typed) with `sd_g` = 5 %, or, without
//! one, the image diagonal (a 43 mm lens) with `sd_g` = 0.5, the spread of
//! the lenses that take portraits. The head is metric (the model's units), so the distance between
//! the cameras follows from the prior's size of a head, or from a known
//! length on the face.
//!
//! The start is what keeps it out of wrong minima: each view is first posed
//! on its own with the mean head from several focal lengths, the pairs are
//! refined jointly with the mean head, and the best of those is refined
//! with the modes. The rig it yields is in the frontal camera's frame
//! (origin at its centre, `x` along the image columns, `y` along the rows,
//! `z` forward).
use std::collections::BTreeMap;

use nalgebra::{
    DMatrix, DVector, Isometry3, Matrix2x3, Matrix3, Point2, Point3, Rotation3, Translation3,
    UnitQuaternion, Vector3,
};

use crate::camera::{Camera, ProfileSide, Rig, View};
use crate::model::Model;
use crate::rigid::{euler_rotation, similarity_derivatives};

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

/// What the estimate starts from.
#[derive(Clone, Debug, PartialEq)]
pub struct EstimateInput<'a> {
    /// Feature name -> pixel, frontal and profile photo.
    pub marks: [&'a BTreeMap<String, Point2<f64>>; 2],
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
    /// Standard deviation of a mark, pixels.
    pub mark_sd_px: f64,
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
            mark_sd_px: 2.0,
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
    /// Things to know.
    pub warnings: Vec<EstimateWarning>,
    /// The state a re-estimate starts from.
    pub state: EstimateState,
    /// Starts tried (1 for a warm start).
    pub starts: usize,
    /// LM iterations over all starts and rounds.
    pub iterations: usize,
}

/// The estimate's parameters, in model units: a re-estimate (during a
/// drag) starts from them.
#[derive(Clone, Debug, PartialEq)]
pub struct EstimateState {
    /// Per view, the head's rotation in the camera, model to camera.
    rotation: [Matrix3<f64>; 2],
    /// Per view, the head's translation in the camera, model units.
    translation: [Vector3<f64>; 2],
    /// Per view, `ln f`.
    log_focal: [f64; 2],
    /// The mode weights.
    weights: Vec<f64>,
    /// The marks' robust weights, frontal marks then profile marks in
    /// name order.
    trust: Vec<f64>,
}

/// One mark in the problem.
struct Mark {
    view: usize,
    /// Index into the nodes.
    node: usize,
    px: Point2<f64>,
}

/// The fixed data of a problem.
struct Problem<'a> {
    nodes: Vec<Point3<f64>>,
    /// `[node][xyz][mode]`, `modes` each.
    blocks: Vec<f64>,
    modes: usize,
    marks: Vec<Mark>,
    centres: [[f64; 2]; 2],
    /// Prior on `ln f`: centre and width, per view; `None`: held fixed.
    focal_prior: [(f64, f64); 2],
    options: &'a EstimateOptions,
    point_sd: f64,
}

/// Parameters: per view 3 angles (about the base rotation), 3 translation,
/// `ln f`; then the weights.
#[derive(Clone, Debug)]
struct Params {
    base: [Matrix3<f64>; 2],
    x: DVector<f64>,
}

const PER_VIEW: usize = 7;

/// Views closer than this show the face from the same side: refused.
pub const MIN_ANGLE_DEG: f64 = 20.0;

impl Params {
    fn from_state(s: &EstimateState, modes: usize) -> Params {
        let mut x = DVector::zeros(2 * PER_VIEW + modes);
        for v in 0..2 {
            x.fixed_rows_mut::<3>(PER_VIEW * v + 3)
                .copy_from(&s.translation[v]);
            x[PER_VIEW * v + 6] = s.log_focal[v];
        }
        for k in 0..modes {
            x[2 * PER_VIEW + k] = s.weights.get(k).copied().unwrap_or(0.0);
        }
        Params {
            base: s.rotation,
            x,
        }
    }

    fn state(&self) -> EstimateState {
        let m = self.x.len() - 2 * PER_VIEW;
        EstimateState {
            rotation: [self.rotation(0), self.rotation(1)],
            translation: [self.translation(0), self.translation(1)],
            log_focal: [self.x[6], self.x[PER_VIEW + 6]],
            weights: self.x.rows(2 * PER_VIEW, m).iter().copied().collect(),
            trust: Vec::new(),
        }
    }

    fn angles(&self, v: usize) -> [f64; 3] {
        let o = PER_VIEW * v;
        [self.x[o], self.x[o + 1], self.x[o + 2]]
    }
    fn rotation(&self, v: usize) -> Matrix3<f64> {
        let [a, b, c] = self.angles(v);
        euler_rotation(a, b, c) * self.base[v]
    }
    fn translation(&self, v: usize) -> Vector3<f64> {
        self.x.fixed_rows::<3>(PER_VIEW * v + 3).into_owned()
    }
    fn focal(&self, v: usize) -> f64 {
        self.x[PER_VIEW * v + 6].exp()
    }
    fn weights(&self) -> nalgebra::DVectorView<'_, f64> {
        self.x.rows(2 * PER_VIEW, self.x.len() - 2 * PER_VIEW)
    }
}

impl Problem<'_> {
    fn shaped(&self, i: usize, w: &[f64]) -> Point3<f64> {
        let m = self.modes;
        let dot = |a: usize| {
            self.blocks[(3 * i + a) * m..(3 * i + a + 1) * m]
                .iter()
                .zip(w)
                .map(|(b, w)| b * w)
                .sum::<f64>()
        };
        self.nodes[i] + Vector3::new(dot(0), dot(1), dot(2))
    }

    /// Each mark's standard deviation at `p`: marking noise and the model's
    /// error projected at the point's depth.
    fn mark_sds(&self, p: &Params) -> Vec<f64> {
        let w: Vec<f64> = p.weights().iter().copied().collect();
        self.marks
            .iter()
            .map(|mk| {
                let z = (p.rotation(mk.view) * self.shaped(mk.node, &w).coords
                    + p.translation(mk.view))
                .z;
                let model = p.focal(mk.view) * self.point_sd / z.abs().max(1e-9);
                self.options.mark_sd_px.hypot(model)
            })
            .collect()
    }

    /// Residuals (and with `jac`, their Jacobian) at `p`. `None` where a
    /// point falls behind its camera.
    fn evaluate(
        &self,
        p: &Params,
        sds: &[f64],
        rho: &[f64],
        jac: bool,
    ) -> Option<(DVector<f64>, Option<DMatrix<f64>>)> {
        let m = self.modes;
        let n = 2 * PER_VIEW + m;
        let rows = 2 * self.marks.len() + m + 2;
        let mut r = DVector::zeros(rows);
        let mut j = jac.then(|| DMatrix::zeros(rows, n));
        let w: Vec<f64> = p.weights().iter().copied().collect();
        let views: [_; 2] = std::array::from_fn(|v| {
            let [a, b, c] = p.angles(v);
            let d = similarity_derivatives(
                &nalgebra::Vector::<f64, nalgebra::U7, _>::from_column_slice(&[
                    a, b, c, 0.0, 0.0, 0.0, 1.0,
                ]),
            );
            (d, p.rotation(v), p.translation(v), p.focal(v))
        });
        for (k, mk) in self.marks.iter().enumerate() {
            let (d, rot, t, f) = &views[mk.view];
            let base = p.base[mk.view];
            let y = base * self.shaped(mk.node, &w).coords;
            let q = d[3] * y + t;
            if q.z < 1e-6 {
                return None;
            }
            let (u, v) = (q.x / q.z, q.y / q.z);
            let c = self.centres[mk.view];
            let s = rho[k].sqrt() / sds[k];
            r[2 * k] = s * (f * u + c[0] - mk.px.x);
            r[2 * k + 1] = s * (f * v + c[1] - mk.px.y);
            if let Some(j) = j.as_mut() {
                let jp = Matrix2x3::new(1.0, 0.0, -u, 0.0, 1.0, -v) * (s * f / q.z);
                let o = PER_VIEW * mk.view;
                for a in 0..3 {
                    let col = jp * (d[a] * y);
                    j[(2 * k, o + a)] = col.x;
                    j[(2 * k + 1, o + a)] = col.y;
                    j[(2 * k, o + 3 + a)] = jp[(0, a)];
                    j[(2 * k + 1, o + 3 + a)] = jp[(1, a)];
                }
                j[(2 * k, o + 6)] = s * f * u;
                j[(2 * k + 1, o + 6)] = s * f * v;
                let jr = jp * rot;
                for mode in 0..m {
                    let b = Vector3::new(
                        self.blocks[3 * mk.node * m + mode],
                        self.blocks[(3 * mk.node + 1) * m + mode],
                        self.blocks[(3 * mk.node + 2) * m + mode],
                    );
                    let col = jr * b;
                    j[(2 * k, 2 * PER_VIEW + mode)] = col.x;
                    j[(2 * k + 1, 2 * PER_VIEW + mode)] = col.y;
                }
            }
        }
        let o = 2 * self.marks.len();
        for mode in 0..m {
            r[o + mode] = w[mode];
            if let Some(j) = j.as_mut() {
                j[(o + mode, 2 * PER_VIEW + mode)] = 1.0;
            }
        }
        for v in 0..2 {
            let (centre, width) = self.focal_prior[v];
            r[o + m + v] = (p.x[PER_VIEW * v + 6] - centre) / width;
            if let Some(j) = j.as_mut() {
                j[(o + m + v, PER_VIEW * v + 6)] = 1.0 / width;
            }
        }
        Some((r, j))
    }
}

/// Levenberg-Marquardt on the free parameters (`free[k]`), normal
/// equations with Marquardt's diagonal scaling. Returns the cost
/// `|r|^2 / 2` at the end and the iterations taken.
fn minimise(
    problem: &Problem<'_>,
    p: &mut Params,
    free: &[bool],
    sds: &[f64],
    rho: &[f64],
    max_iterations: usize,
) -> Option<(f64, usize)> {
    let idx: Vec<usize> = (0..free.len()).filter(|&k| free[k]).collect();
    let (mut r, mut j) = problem.evaluate(p, sds, rho, true)?;
    let mut cost = r.norm_squared() / 2.0;
    let mut lambda = 1e-3;
    let mut iterations = 0;
    while iterations < max_iterations {
        iterations += 1;
        let jf = j.as_ref()?.select_columns(&idx);
        let (h, g) = normal_equations(&jf, &r);
        let mut stepped = false;
        while lambda < 1e10 {
            let mut a = h.clone();
            for k in 0..idx.len() {
                a[(k, k)] += lambda * h[(k, k)].max(1e-9);
            }
            let Some(chol) = a.cholesky() else {
                lambda *= 10.0;
                continue;
            };
            let step = chol.solve(&(-&g));
            let mut trial = p.clone();
            for (k, &i) in idx.iter().enumerate() {
                trial.x[i] += step[k];
            }
            match problem.evaluate(&trial, sds, rho, false) {
                Some((rt, _)) if rt.norm_squared() / 2.0 < cost => {
                    let new_cost = rt.norm_squared() / 2.0;
                    let small = cost - new_cost < 1e-7 * cost
                        || step.norm() < 1e-9 * (1.0 + trial.x.norm());
                    *p = trial;
                    cost = new_cost;
                    lambda = (lambda / 3.0).max(1e-12);
                    stepped = !small;
                    break;
                }
                _ => lambda *= 4.0,
            }
        }
        if !stepped {
            break;
        }
        let (rn, jn) = problem.evaluate(p, sds, rho, true)?;
        r = rn;
        j = jn;
    }
    Some((cost, iterations))
}

/// `J^T J` and `J^T r`, the symmetric product filled from its upper half
/// (columns are contiguous: each entry is one dot product).
fn normal_equations(j: &DMatrix<f64>, r: &DVector<f64>) -> (DMatrix<f64>, DVector<f64>) {
    let n = j.ncols();
    let mut h = DMatrix::zeros(n, n);
    for a in 0..n {
        let ca = j.column(a);
        for b in a..n {
            let v = ca.dot(&j.column(b));
            h[(a, b)] = v;
            h[(b, a)] = v;
        }
    }
    (h, j.tr_mul(r))
}

/// A camera's head pose from the mean head: rotation `base`, translation
/// from the marks' centroid and spread at focal `f`.
fn initial_pose(problem: &Problem<'_>, view: usize, base: &Matrix3<f64>, f: f64) -> Vector3<f64> {
    let marks: Vec<&Mark> = problem.marks.iter().filter(|m| m.view == view).collect();
    let n = marks.len() as f64;
    let mc = marks
        .iter()
        .map(|m| m.px.coords)
        .sum::<nalgebra::Vector2<f64>>()
        / n;
    let pts: Vec<Vector3<f64>> = marks
        .iter()
        .map(|m| base * problem.nodes[m.node].coords)
        .collect();
    let pc = pts.iter().sum::<Vector3<f64>>() / n;
    let spread_px = (marks
        .iter()
        .map(|m| (m.px.coords - mc).norm_squared())
        .sum::<f64>()
        / n)
        .sqrt();
    let spread_model = (pts
        .iter()
        .map(|p| (p - pc).xy().norm_squared())
        .sum::<f64>()
        / n)
        .sqrt();
    let z = f * spread_model / spread_px.max(1e-9);
    let c = problem.centres[view];
    Vector3::new((mc.x - c[0]) / f * z, (mc.y - c[1]) / f * z, z) - pc
}

/// The head's rotation in each camera when it faces it (front) or shows
/// it its `side` (profile): model x to the subject's left, y up, z out of
/// the face; camera x right, y down, z forward.
fn facing(view: View, side: ProfileSide) -> Matrix3<f64> {
    // Columns: where the model's x, y and z axes point in the camera.
    let (x, z) = match (view, side) {
        (View::Front, _) => (Vector3::x(), -Vector3::z()),
        (View::Profile, ProfileSide::Right) => (Vector3::z(), Vector3::x()),
        (View::Profile, ProfileSide::Left) => (-Vector3::z(), -Vector3::x()),
    };
    Matrix3::from_columns(&[x, -Vector3::y(), z])
}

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

fn check_input(model: &Model, input: &EstimateInput<'_>) -> Result<Vec<Mark>, EstimateError> {
    let mut marks = Vec::new();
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
            marks.push(Mark {
                view: v,
                node: i,
                px: *px,
            });
        }
        let own: Vec<Point2<f64>> = marks.iter().filter(|m| m.view == v).map(|m| m.px).collect();
        const NEED: usize = 6;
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

fn solve_once(
    model: &Model,
    input: &EstimateInput<'_>,
    options: &EstimateOptions,
    warm: Option<&EstimateState>,
) -> Result<RigEstimate, EstimateError> {
    let marks = check_input(model, input)?;
    let all_modes = model.modes().map_or(0, |m| m.count());
    let modes = all_modes.min(options.max_modes);
    let ids: Vec<usize> = (0..model.features.len()).collect();
    let nodes: Vec<Point3<f64>> = ids.iter().map(|&i| model.node(i)).collect();
    let blocks = model.node_blocks(&ids, modes);
    let focal_prior: [(f64, f64); 2] = std::array::from_fn(|v| {
        let g = &input.cameras[v];
        match g.focal_px {
            Some(f) => (f.ln(), options.guess_sd),
            None => (g.diagonal().ln(), options.free_focal_sd),
        }
    });
    let problem = Problem {
        nodes,
        blocks,
        modes,
        marks,
        centres: [input.cameras[0].centre(), input.cameras[1].centre()],
        focal_prior,
        options,
        point_sd: options.point_sd * model.size(),
    };
    let n = 2 * PER_VIEW + modes;
    let mut free = vec![true; n];
    for v in 0..2 {
        free[PER_VIEW * v + 6] = !input.cameras[v].locked || input.cameras[v].focal_px.is_none();
    }
    let (candidates, starts, mut iterations) = match warm {
        Some(state) => (vec![Params::from_state(state, modes)], 1, 0),
        None => start(&problem, input)?,
    };
    // The best few starts refined with the modes; the lowest cost wins.
    let ones = vec![1.0; problem.marks.len()];
    let mut best: Option<(f64, Params)> = None;
    for mut p in candidates.into_iter().take(options.refined_starts.max(1)) {
        rebase(&mut p);
        let sds = problem.mark_sds(&p);
        let Some((cost, its)) = minimise(&problem, &mut p, &free, &sds, &ones, 100) else {
            continue;
        };
        iterations += its;
        if best.as_ref().is_none_or(|(c, _)| cost < *c) {
            best = Some((cost, p));
        }
    }
    let (_, mut params) = best.ok_or(EstimateError::NoSolution)?;
    rebase(&mut params);
    // A warm start keeps the marks' trust and refines once.
    let (mut rho, rounds) = match warm {
        Some(state) if state.trust.len() == problem.marks.len() => (state.trust.clone(), 1),
        _ => (vec![1.0; problem.marks.len()], options.max_rounds.max(1)),
    };
    for round in 0..rounds {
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
        if rounds > 1 {
            rho = new_rho;
        }
        if change < 0.05 && round > 0 {
            break;
        }
    }
    let estimate = summarise(model, input, &problem, &params, &rho, starts, iterations);
    if estimate.angle_deg < MIN_ANGLE_DEG {
        return Err(EstimateError::SameSide {
            degrees: estimate.angle_deg,
        });
    }
    Ok(estimate)
}

/// Moves the small angles into the base rotations.
fn rebase(p: &mut Params) {
    for v in 0..2 {
        p.base[v] = p.rotation(v);
        for a in 0..3 {
            p.x[PER_VIEW * v + a] = 0.0;
        }
    }
}

/// Cauchy weights of the marks from their current residuals, in units of
/// a robust scale (the median mark's normalised residual, at least 1).
fn robust_weights(problem: &Problem<'_>, p: &Params, options: &EstimateOptions) -> Vec<f64> {
    let sds = problem.mark_sds(p);
    let ones = vec![1.0; problem.marks.len()];
    let Some((r, _)) = problem.evaluate(p, &sds, &ones, false) else {
        return ones;
    };
    let u: Vec<f64> = (0..problem.marks.len())
        .map(|k| r[2 * k].hypot(r[2 * k + 1]))
        .collect();
    let mut sorted = u.clone();
    sorted.sort_by(f64::total_cmp);
    let scale = sorted[sorted.len() / 2].max(1.0);
    u.iter()
        .map(|u| 1.0 / (1.0 + (u / (options.cauchy_k * scale)).powi(2)))
        .collect()
}

/// The robust start: each view posed alone with the mean head from several
/// focal lengths; each pair refined jointly with the mean head; the best.
fn start(
    problem: &Problem<'_>,
    input: &EstimateInput<'_>,
) -> Result<(Vec<Params>, usize, usize), EstimateError> {
    let n = 2 * PER_VIEW + problem.modes;
    let focals: [Vec<f64>; 2] = std::array::from_fn(|v| {
        let g = &input.cameras[v];
        match g.focal_px {
            Some(f) => vec![f],
            None => [0.5, 0.8, 1.3, 2.1]
                .iter()
                .map(|k| k * g.diagonal())
                .collect(),
        }
    });
    let count = focals[0].len().max(focals[1].len());
    let ones = vec![1.0; problem.marks.len()];
    let mut found: Vec<(f64, Params)> = Vec::new();
    let mut iterations = 0;
    let mean_only: Vec<bool> = (0..n)
        .map(|k| k < 2 * PER_VIEW && !(k % PER_VIEW == 6 && input.cameras[k / PER_VIEW].locked))
        .collect();
    for s in 0..count {
        let mut p = Params {
            base: [
                facing(View::Front, input.side),
                facing(View::Profile, input.side),
            ],
            x: DVector::zeros(n),
        };
        for v in 0..2 {
            let f = focals[v][s.min(focals[v].len() - 1)];
            let t = initial_pose(problem, v, &p.base[v], f);
            p.x.fixed_rows_mut::<3>(PER_VIEW * v + 3).copy_from(&t);
            p.x[PER_VIEW * v + 6] = f.ln();
        }
        // Each view alone, then both (the views share nothing but the
        // mean head here, so "alone" is the joint problem's blocks).
        let sds = problem.mark_sds(&p);
        let Some((_, its)) = minimise(problem, &mut p, &mean_only, &sds, &ones, 50) else {
            continue;
        };
        iterations += its;
        rebase(&mut p);
        let sds = problem.mark_sds(&p);
        let Some((cost, its)) = minimise(problem, &mut p, &mean_only, &sds, &ones, 50) else {
            continue;
        };
        iterations += its;
        found.push((cost, p));
    }
    if found.is_empty() {
        return Err(EstimateError::NoSolution);
    }
    found.sort_by(|a, b| a.0.total_cmp(&b.0));
    Ok((
        found.into_iter().map(|(_, p)| p).collect(),
        count,
        iterations,
    ))
}

fn summarise(
    model: &Model,
    input: &EstimateInput<'_>,
    problem: &Problem<'_>,
    p: &Params,
    rho: &[f64],
    starts: usize,
    iterations: usize,
) -> RigEstimate {
    let w: Vec<f64> = p.weights().iter().copied().collect();
    let shaped: Vec<Point3<f64>> = (0..problem.nodes.len())
        .map(|i| problem.shaped(i, &w))
        .collect();
    // Size: known length, or the prior's.
    let (scale, size_from) = match &input.known_length {
        Some(k) => {
            let [a, b] =
                [&k.between[0], &k.between[1]].map(|name| model.feature_index(name).unwrap_or(0));
            let model_length = (shaped[a] - shaped[b]).norm() * input.rig_per_model;
            (k.length / model_length, SizeSource::KnownLength)
        }
        None => (1.0, SizeSource::Prior),
    };
    let g = input.rig_per_model * scale;
    let (r1, r2) = (p.rotation(0), p.rotation(1));
    let (t1, t2) = (p.translation(0), p.translation(1));
    let r12 = r2 * r1.transpose();
    let camera = |v: usize, from_rig: Isometry3<f64>| {
        let c = input.cameras[v].centre();
        Camera {
            fx: p.focal(v),
            fy: p.focal(v),
            cx: c[0],
            cy: c[1],
            camera_from_rig: from_rig,
        }
    };
    let rig = Rig {
        front: camera(0, Isometry3::identity()),
        profile: camera(
            1,
            Isometry3::from_parts(
                Translation3::from(g * (t2 - r12 * t1)),
                UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r12)),
            ),
        ),
    };

    // Uncertainties: the inverse of J^T J at the optimum, scaled up by the
    // residuals where they exceed their standard deviations.
    let sds = problem.mark_sds(p);
    let (r, j) = problem
        .evaluate(p, &sds, rho, true)
        .unwrap_or_else(|| (DVector::zeros(0), None));
    let data_rows = 2 * problem.marks.len();
    let chi = if data_rows > 0 && r.len() >= data_rows {
        r.rows(0, data_rows).norm_squared() / data_rows as f64
    } else {
        1.0
    };
    let cov = j
        .and_then(|j| j.tr_mul(&j).try_inverse())
        .map(|c| c * chi.max(1.0));
    let sd_of_gradient = |grad: &DVector<f64>| -> f64 {
        cov.as_ref()
            .map_or(f64::NAN, |cov| grad.dot(&(cov * grad)).max(0.0).sqrt())
    };
    // Central differences over the parameters `of` (the others do not
    // change `f`).
    let sd_of = |f: &dyn Fn(&Params) -> f64, of: &[usize]| -> f64 {
        let mut grad = DVector::zeros(p.x.len());
        for &k in of {
            let h = 1e-6 * (1.0 + p.x[k].abs());
            let (mut a, mut b) = (p.clone(), p.clone());
            a.x[k] += h;
            b.x[k] -= h;
            grad[k] = (f(&a) - f(&b)) / (2.0 * h);
        }
        sd_of_gradient(&grad)
    };
    // The centroid of the nodes is linear in the weights: c0 + C w.
    let count = problem.nodes.len();
    let c0 = problem.nodes.iter().map(|p| p.coords).sum::<Vector3<f64>>() / count as f64;
    let m = problem.modes;
    let centroid_blocks: Vec<Vector3<f64>> = (0..m)
        .map(|k| {
            (0..count)
                .map(|i| {
                    Vector3::new(
                        problem.blocks[3 * i * m + k],
                        problem.blocks[(3 * i + 1) * m + k],
                        problem.blocks[(3 * i + 2) * m + k],
                    )
                })
                .sum::<Vector3<f64>>()
                / count as f64
        })
        .collect();
    let centre_of = |q: &Params, v: usize| {
        let c = q
            .weights()
            .iter()
            .zip(&centroid_blocks)
            .fold(c0, |c, (w, b)| c + b * *w);
        (q.rotation(v) * c + q.translation(v)).norm() * g
    };
    let angle = |q: &Params| {
        Rotation3::from_matrix_unchecked(q.rotation(1) * q.rotation(0).transpose())
            .angle()
            .to_degrees()
    };
    let size_now = rms_size(&shaped);
    let size = size_now / rms_size(&problem.nodes) * scale;
    // d size / d w_k = sum_i (p_i - c) . B_ik / (n size): the centroid's
    // own change sums to zero against the offsets.
    let size_sd = match size_from {
        SizeSource::KnownLength => 0.0,
        SizeSource::Prior => {
            let c = shaped.iter().map(|p| p.coords).sum::<Vector3<f64>>() / count as f64;
            let mut grad = DVector::zeros(p.x.len());
            for (i, q) in shaped.iter().enumerate() {
                let d = q.coords - c;
                for k in 0..m {
                    grad[2 * PER_VIEW + k] += d.x * problem.blocks[3 * i * m + k]
                        + d.y * problem.blocks[(3 * i + 1) * m + k]
                        + d.z * problem.blocks[(3 * i + 2) * m + k];
                }
            }
            sd_of_gradient(&(grad / (count as f64 * size_now))) / size_now
        }
    };
    let all: Vec<usize> = (0..p.x.len()).collect();
    let cameras: [CameraEstimate; 2] = std::array::from_fn(|v| {
        let marks: Vec<usize> = (0..problem.marks.len())
            .filter(|&k| problem.marks[k].view == v)
            .collect();
        let cam = rig.camera(if v == 0 { View::Front } else { View::Profile });
        let in_rig = |i: usize| Point3::from((r1 * shaped[i].coords + t1) * g);
        let sq: f64 = marks
            .iter()
            .map(|&k| {
                let mk = &problem.marks[k];
                cam.project(&in_rig(mk.node))
                    .map_or(f64::INFINITY, |q| (q - mk.px).norm_squared())
            })
            .sum();
        let f = p.focal(v);
        CameraEstimate {
            focal_px: f,
            focal_sd_px: f * sd_of(&|q: &Params| q.x[PER_VIEW * v + 6], &[PER_VIEW * v + 6]),
            distance: centre_of(p, v),
            distance_sd: sd_of(&|q: &Params| centre_of(q, v), &all),
            rms_px: (sq / marks.len().max(1) as f64).sqrt(),
            marks: marks.len(),
        }
    });
    let angle_deg = angle(p);
    let mut warnings = Vec::new();
    for (v, view) in [View::Front, View::Profile].into_iter().enumerate() {
        let guess = &input.cameras[v];
        let c = &cameras[v];
        match guess.focal_px {
            Some(gf) if !guess.locked => {
                if let Some(said) = contradicted(c, gf, problem.options.guess_sd) {
                    warnings.push(EstimateWarning::FocalContradictsGuess {
                        view,
                        guess: gf,
                        estimate: said,
                    });
                }
            }
            Some(_) => {}
            None => {
                let sd = c.focal_sd_px / c.focal_px;
                if sd > 0.25 {
                    warnings.push(EstimateWarning::UncertainFocal { view, sd });
                }
            }
        }
    }
    if angle_deg < 45.0 {
        warnings.push(EstimateWarning::NarrowViews { degrees: angle_deg });
    }
    if size_from == SizeSource::Prior {
        warnings.push(EstimateWarning::SizeFromPrior { sd: size_sd });
    }
    RigEstimate {
        rig,
        cameras,
        angle_deg,
        angle_sd_deg: sd_of(&angle, &[0, 1, 2, PER_VIEW, PER_VIEW + 1, PER_VIEW + 2]),
        size,
        size_sd,
        size_from,
        weights: w,
        warnings,
        state: EstimateState {
            trust: rho.to_vec(),
            ..p.state()
        },
        starts,
        iterations,
    }
}

/// Where the marks alone would put the focal length, if they contradict
/// the guess `guess` (of log standard deviation `guess_sd`): the estimate
/// is the guess and the marks fused, so the marks' own estimate and
/// spread follow from the two (Gaussian, linearised), and a contradiction
/// is the two more than three of their joint standard deviations apart.
fn contradicted(c: &CameraEstimate, guess: f64, guess_sd: f64) -> Option<f64> {
    let post = c.focal_sd_px / c.focal_px;
    let data_precision = 1.0 / (post * post) - 1.0 / (guess_sd * guess_sd);
    if !(data_precision > 1e-12) {
        return None;
    }
    let data_var = 1.0 / data_precision;
    let (mu, g) = (c.focal_px.ln(), guess.ln());
    let said = mu + (mu - g) * data_var / (guess_sd * guess_sd);
    let apart = (said - g).abs() / (data_var + guess_sd * guess_sd).sqrt();
    (apart > 3.0).then(|| said.exp())
}

fn rms_size(points: &[Point3<f64>]) -> f64 {
    let n = points.len().max(1) as f64;
    let c = points.iter().map(|p| p.coords).sum::<Vector3<f64>>() / n;
    (points
        .iter()
        .map(|p| (p.coords - c).norm_squared())
        .sum::<f64>()
        / n)
        .sqrt()
}
