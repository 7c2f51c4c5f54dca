//! The whole method in one call, stage by stage: the marks become 3D
//! points (`points`), the head is placed on them (rigid), the identity
//! prior fits its shape (`identity`), the parts fit what is left
//! (`parts`), every vertex follows (`mesh`).
use std::collections::BTreeMap;
use std::time::Instant;

use nalgebra::{Point2, Point3};

use crate::border::Affine;
use crate::camera::{Rig, View};
use crate::model::Model;
use crate::parts::{PartFit, PartOptions};
use crate::prior::{PriorFit, PriorOptions};
use crate::rigid::{Pose, RigidError, RigidFit, RigidOptions};
use crate::symmetry::Plane;
use crate::triangulate::TriangulateError;

mod identity;
mod mesh;
mod parts;
mod points;
pub use points::MIN_MARK_SPREAD_PX;

/// The user's marks on the two photos, and the cameras that took them.
#[derive(Clone, Debug, PartialEq)]
pub struct Views {
    /// The cameras.
    pub rig: Rig,
    /// Feature name -> pixel in the frontal photo.
    pub front: BTreeMap<String, Point2<f64>>,
    /// Feature name -> pixel in the profile photo.
    pub profile: BTreeMap<String, Point2<f64>>,
    /// Per view (front, profile), points tied to vertices rather than
    /// features: the landmarks a detector finds beside them (MediaPipe's
    /// in the frontal photo, the ear in the profile).
    pub landmarks: [Vec<VertexMark>; 2],
    /// Per view (front, profile), the standard deviation in pixels of each
    /// point a detector found. A point without one is the user's own, of
    /// [`MARK_SD_PX`]: triangulation weighs each photo's mark by its
    /// deviation, and where the view has found points too, the user's own
    /// correct the detector, so the identity prior's robust loss does not
    /// discount them (the camera estimate weighs them like every point).
    /// Empty: every point the user's, weighed alike.
    pub point_sd: [BTreeMap<String, f64>; 2],
}

/// The standard deviation of a point the user placed, pixels.
pub const MARK_SD_PX: f64 = 2.0;

/// A correction's standard deviation as a share of the found mark's in
/// the other photo ([`Views::sds`]): small enough that the found mark
/// moves the point along the correction's ray alone.
pub const HELD: f64 = 1e-3;

/// A point of a photo tied to a vertex of the model rather than to a
/// feature: a landmark that a detector finds (`face_detect`). The
/// identity prior and the camera estimate fit these beside the features,
/// each by its own uncertainty; the parts act on the features alone.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VertexMark {
    /// The model's vertex.
    pub vertex: u32,
    /// Where the photo shows it, pixels.
    pub px: Point2<f64>,
    /// Its standard deviation, pixels.
    pub sd_px: f64,
}

impl VertexMark {
    /// Whether it is usable with a model of `vertices` vertices: the vertex
    /// exists, the pixel is finite, the deviation positive.
    pub fn is_valid(&self, vertices: usize) -> bool {
        (self.vertex as usize) < vertices
            && self.px.x.is_finite()
            && self.px.y.is_finite()
            && self.sd_px.is_finite()
            && self.sd_px > 0.0
    }
}

/// The first of `view`'s `landmarks` not usable with a model of `vertices`
/// vertices ([`VertexMark::is_valid`]), as the error that says so.
pub(crate) fn bad_landmark(
    view: View,
    landmarks: &[VertexMark],
    vertices: usize,
) -> Option<AdaptError> {
    let (index, m) = (landmarks.iter().enumerate()).find(|(_, m)| !m.is_valid(vertices))?;
    Some(AdaptError::BadLandmark {
        view,
        index,
        vertex: m.vertex,
        vertices,
    })
}

/// How near a landmark must lie to a point the user placed to give way to
/// it, as a share of the model's eye span (between the outer corners).
pub const GIVES_WAY_WITHIN: f64 = 0.25;

/// Whether the point `name` is the user's own in a view whose found
/// points have the deviations `found_sd`: it has none of its own (a
/// detector's point has one; the user's, placed or moved, has none), and
/// some point has one (else the marks tell nothing of who placed them: an
/// older views file).
pub fn is_users_own(name: &str, found_sd: &BTreeMap<String, f64>) -> bool {
    !found_sd.is_empty() && !found_sd.contains_key(name)
}

/// The frontal points of `points` that are the user's own
/// ([`is_users_own`]).
pub fn users_own<'a>(
    points: impl IntoIterator<Item = &'a String>,
    found_sd: &BTreeMap<String, f64>,
) -> Vec<&'a str> {
    (points.into_iter())
        .map(String::as_str)
        .filter(|n| is_users_own(n, found_sd))
        .collect()
}

/// `landmarks` less those near a frontal feature of `own` (the points the
/// user placed or moved, not those a detector found): a detector that
/// missed such a point by enough for the user to move it missed the
/// landmarks around it too, and those would outvote the user's point.
/// Near: within [`GIVES_WAY_WITHIN`] of the eye span of the feature's
/// vertex on the generic model.
pub fn landmarks_beside<'a>(
    model: &Model,
    landmarks: &[VertexMark],
    own: impl IntoIterator<Item = &'a str>,
) -> Vec<VertexMark> {
    let positions = &model.mesh.positions;
    let at = |name: &str| {
        let f = &model.features[model.feature_index(name)?];
        positions.get(f.vertex as usize)
    };
    let own: Vec<&Point3<f64>> = own.into_iter().filter_map(at).collect();
    if own.is_empty() {
        return landmarks.to_vec();
    }
    let span = match (at("eye_l_outer"), at("eye_r_outer")) {
        (Some(a), Some(b)) => (a - b).norm(),
        // A model without eye corners: a tenth of its size.
        _ => {
            let (lo, hi) = positions.iter().fold(
                (Point3::from([f64::MAX; 3]), Point3::from([f64::MIN; 3])),
                |(lo, hi), p| (lo.inf(p), hi.sup(p)),
            );
            0.1 * (hi - lo).norm()
        }
    };
    let reach = GIVES_WAY_WITHIN * span;
    landmarks
        .iter()
        .filter(|m| {
            positions
                .get(m.vertex as usize)
                .is_none_or(|p| own.iter().all(|o| (p - *o).norm() > reach))
        })
        .copied()
        .collect()
}

impl Views {
    /// The standard deviations of feature `name`'s marks (front, profile),
    /// pixels: a found point's own, the user's [`MARK_SD_PX`]. A correction
    /// of the detector beside a found mark in the other photo is held: it
    /// has [`HELD`] of that mark's, so the point lies on the correction's
    /// ray and the found mark gives only its depth.
    pub fn sds(&self, name: &str) -> [f64; 2] {
        let found = self.point_sd.each_ref().map(|m| m.get(name).copied());
        [0, 1].map(|k| {
            found[k].unwrap_or(match found[1 - k] {
                Some(other) if self.corrects(k, name) => HELD * other,
                _ => MARK_SD_PX,
            })
        })
    }

    /// Whether feature `name` is the user's own in some view that has
    /// found points too ([`is_users_own`]): a correction of the detector.
    pub fn corrects_detector(&self, name: &str) -> bool {
        (0..2).any(|k| self.corrects(k, name))
    }

    /// Whether the mark of `name` in view `k` (0 front, 1 profile) is a
    /// correction of the detector.
    fn corrects(&self, k: usize, name: &str) -> bool {
        let marks = [&self.front, &self.profile][k];
        marks.contains_key(name) && is_users_own(name, &self.point_sd[k])
    }

    /// The marks of one view.
    pub fn points(&self, view: View) -> &BTreeMap<String, Point2<f64>> {
        match view {
            View::Front => &self.front,
            View::Profile => &self.profile,
        }
    }
}

/// How far the adaptation goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Stage {
    /// Triangulation and the rigid fit only.
    Rigid,
    /// Rigid, then the identity prior: pose and shape modes fitted jointly
    /// (the rigid stage where the model has no modes).
    Prior,
    /// Rigid, the prior (where the model has modes), then the parts and the
    /// border on what the prior leaves (and the spline if asked).
    #[default]
    Full,
}

/// How a point seen in one photo only gets its depth.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum OneViewRule {
    /// Mirror the counterpart across the face's symmetry plane (fitted to the
    /// data) and take the closest point on the point's own ray; a midline
    /// point goes where its ray meets the plane. The default: about 1.1 mm
    /// from the truth on synthetic people.
    #[default]
    Symmetric,
    /// As `Symmetric`, but across the rigidly placed model's own plane.
    ModelPlane,
    /// The closest point on the ray to the rigidly placed model's node.
    ModelDepth,
}

/// How border nodes (vertices of no part) are placed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Fill {
    /// Harmonic interpolation of the parts' displacements: the paper's
    /// linear interpolation, generalised to a border of any width.
    Harmonic,
    /// A smooth spline through all feature displacements carries the
    /// border; the harmonic interpolation adds only each part's deviation
    /// from that spline. Far from every part the face then follows the
    /// trend of the features instead of their average. Measured better.
    #[default]
    SplineGuided,
}

/// Settings of [`adapt_with`].
#[derive(Clone, Debug, PartialEq)]
pub struct AdaptOptions {
    /// How far to go.
    pub stage: Stage,
    /// The rigid solve (loss, LM settings).
    pub rigid: RigidOptions,
    /// The per-part fit.
    pub parts: PartOptions,
    /// Depth of one-view points.
    pub one_view: OneViewRule,
    /// Remove the remaining feature residuals with a smooth spline.
    pub spline: bool,
    /// How the border nodes follow the parts.
    pub fill: Fill,
    /// The identity prior (used where the model has shape modes).
    pub prior: PriorOptions,
    /// For marks in one photo only: a head's feature nodes (rig frame, one
    /// per model feature, e.g. [`crate::calibrate::RigEstimate::head`] of a
    /// one-photo estimate). Where fewer than three points are seen in both
    /// photos, each point is then the closest point on its ray to its node
    /// ([`Placement::PriorDepth`]): the depth is that head's, a guess.
    pub one_photo_head: Option<Vec<Point3<f64>>>,
}

impl Default for AdaptOptions {
    fn default() -> Self {
        AdaptOptions {
            stage: Stage::Full,
            rigid: RigidOptions::default(),
            parts: PartOptions::default(),
            one_view: OneViewRule::Symmetric,
            spline: false,
            fill: Fill::SplineGuided,
            prior: PriorOptions::default(),
            one_photo_head: None,
        }
    }
}

/// Which rule placed a feature point in 3D.
#[derive(Clone, Debug, PartialEq)]
pub enum Placement {
    /// Triangulated from both views; reprojection error in px (front, profile).
    BothViews {
        /// Reprojection error in each view, pixels.
        residual_px: [f64; 2],
    },
    /// Seen in one view; the mirror image of its counterpart, moved onto its ray.
    Mirrored {
        /// The counterpart's name.
        counterpart: String,
    },
    /// A midline point seen in one view, where its ray meets the symmetry plane.
    Midplane,
    /// Seen in one view, at the depth of the rigidly placed model.
    ModelDepth,
    /// Seen in one view, placed again after the prior fit: the closest
    /// point on its ray to the node of the fitted face.
    PriorDepth,
}

/// A feature point in 3D.
#[derive(Clone, Debug, PartialEq)]
pub struct PlacedPoint {
    /// Index into [`Model::features`].
    pub feature: usize,
    /// Position in the rig frame.
    pub point_in_rig: Point3<f64>,
    /// The rule that placed it.
    pub placement: Placement,
}

/// The outcome for one face part.
#[derive(Clone, Debug, PartialEq)]
pub enum PartOutcome {
    /// The part was fitted.
    Fitted(Box<PartFit>),
    /// The part stayed rigid: fewer than three of its feature points are marked.
    Rigid {
        /// How many are marked.
        marked: usize,
        /// How many it has.
        of: usize,
    },
}

impl PartOutcome {
    /// Why a part stayed rigid, in words (`None` for a fitted part).
    pub fn reason(&self) -> Option<String> {
        match self {
            PartOutcome::Fitted(_) => None,
            PartOutcome::Rigid { marked, of } => Some(format!(
                "{marked} of its {of} feature points are marked (it needs three)"
            )),
        }
    }
}

/// Something the user should know about an adaptation; `Display` says it
/// in words (what the CLI prints, the report and the app show).
#[derive(Clone, Debug, PartialEq)]
pub enum Warning {
    /// A note from the model's construction (e.g. vertices no part reaches).
    Model(String),
    /// A part stays rigid: too few of its feature points are marked.
    PartRigid {
        /// The part.
        part: String,
        /// Marked feature points.
        marked: usize,
        /// Its feature points.
        of: usize,
    },
    /// A part's fit was clamped (rotation or stretch).
    PartClamped {
        /// The part.
        part: String,
        /// What was clamped.
        what: String,
    },
    /// The guide spline could not be fitted; the border is filled harmonically.
    NoGuideSpline,
    /// The residual spline could not be fitted; skipped.
    NoResidualSpline,
    /// The points fit the model's mirror image much better than the model:
    /// the marks' right and left are probably swapped.
    Mirrored {
        /// The rigid fit's rms distance, rig units.
        rms: f64,
        /// The rms of the fit with each feature's node its mirror's.
        mirrored_rms: f64,
    },
    /// The fitted face is far outside the population of the shape modes.
    Atypical {
        /// Its Mahalanobis norm.
        norm: f64,
        /// The norm 99.9 % of the population stay below.
        limit: f64,
    },
    /// A point lies far from where the fitted face puts it.
    Misplaced {
        /// The feature.
        feature: String,
        /// Its distance from its node, rig units.
        distance: f64,
        /// That distance over a typical point's (the robust scale: the median
        /// point's distance, at least the point SD).
        times_typical: f64,
        /// How much the prior trusted it (0 to 1).
        trust: f64,
    },
    /// A triangulated point's marks in the two photos disagree.
    MarksDisagree {
        /// The feature.
        feature: String,
        /// About how far apart its two rays pass, rig units.
        apart: f64,
        /// How much the prior trusted it (0 to 1).
        trust: f64,
    },
    /// The head follows the user's correction of a point in one photo and
    /// leaves the point found in the other photo behind.
    FoundLeftBehind {
        /// The feature.
        feature: String,
        /// The photo of the found point.
        view: View,
        /// How far the head's node is from it there, pixels.
        px: f64,
        /// How far the detector typically misses it, pixels.
        sd_px: f64,
    },
}

impl Warning {
    /// The feature the warning is about, if it is about one.
    pub fn feature(&self) -> Option<&str> {
        match self {
            Warning::Misplaced { feature, .. } | Warning::MarksDisagree { feature, .. } => {
                Some(feature)
            }
            _ => None,
        }
    }
}

impl std::fmt::Display for Warning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Warning::Model(text) => f.write_str(text),
            Warning::PartRigid { part, marked, of } => write!(
                f,
                "part '{part}' stays rigid: {marked} of its {of} feature points are marked (it needs three)"
            ),
            Warning::PartClamped { part, what } => write!(f, "part '{part}': {what}"),
            Warning::NoGuideSpline => {
                f.write_str("the guide spline could not be fitted: harmonic fill used")
            }
            Warning::NoResidualSpline => {
                f.write_str("the residual spline could not be fitted; skipped")
            }
            Warning::Mirrored { rms, mirrored_rms } => write!(
                f,
                "the points fit the head's mirror image far better than the head (rms {mirrored_rms:.3} against {rms:.3} rig units): are right and left swapped in the marks? (_r is the subject's own right, on the left of a frontal photo)"
            ),
            Warning::Atypical { norm, limit } => write!(
                f,
                "the fitted face is far outside the population of the model's shape modes (Mahalanobis norm {norm:.1}; 99.9 % of faces are below {limit:.1}): check the marks and the camera"
            ),
            Warning::Misplaced {
                feature,
                distance,
                times_typical,
                trust,
            } => write!(
                f,
                "feature '{feature}' lies {distance:.3} (rig units) from where the fitted face puts it, {times_typical:.1} times as far as a typical point: probably misplaced, so it counts {:.0} % (check it in the photos)",
                100.0 * trust
            ),
            Warning::MarksDisagree {
                feature,
                apart,
                trust,
            } => write!(
                f,
                "feature '{feature}': its marks in the two photos disagree (their rays pass about {apart:.3} rig units apart): probably misplaced in one of them, so it counts {:.0} %",
                100.0 * trust
            ),
            Warning::FoundLeftBehind {
                feature,
                view,
                px,
                sd_px,
            } => write!(
                f,
                "feature '{feature}': the head follows your point and is {px:.0} px from the one found in the {view} photo (found points typically miss by {sd_px:.0} px there): move that one onto the feature too"
            ),
        }
    }
}

/// A found point left this many of its deviations from the head, beside
/// the user's correction in the other photo, is said
/// ([`Warning::FoundLeftBehind`]).
pub const LEFT_BEHIND_SDS: f64 = 3.0;

/// The found points that the head leaves behind to follow the user's
/// correction of the same feature in the other photo.
fn left_behind(model: &Model, views: &Views, residuals: &[FeatureResidual]) -> Vec<Warning> {
    let mut out = Vec::new();
    for r in residuals {
        let feature = &model.features[r.feature].name;
        if !views.corrects_detector(feature) {
            continue;
        }
        for (k, view) in [View::Front, View::Profile].into_iter().enumerate() {
            if let (Some(&sd_px), Some(px)) = (views.point_sd[k].get(feature), r.px[k])
                && px > LEFT_BEHIND_SDS * sd_px
            {
                out.push(Warning::FoundLeftBehind {
                    feature: feature.clone(),
                    view,
                    px,
                    sd_px,
                });
            }
        }
    }
    out
}

/// Distance of a final feature node from its target and its reprojection.
#[derive(Clone, Debug, PartialEq)]
pub struct FeatureResidual {
    /// Index into [`Model::features`].
    pub feature: usize,
    /// 3D distance after the rigid stage, rig units.
    pub rigid: f64,
    /// 3D distance after the prior stage, rig units (where it ran).
    pub prior: Option<f64>,
    /// The prior's robust weight of the point (1 = fully trusted; low: the
    /// point is far from where the face puts it, probably misplaced).
    pub robust_weight: Option<f64>,
    /// 3D distance after the full adaptation, rig units.
    pub full: f64,
    /// Reprojection error of the final node in the views that saw it, px.
    pub px: [Option<f64>; 2],
}

/// Seconds spent in each stage.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Timings {
    /// Triangulation and one-view placement.
    pub points_s: f64,
    /// Rigid fits.
    pub rigid_s: f64,
    /// The prior fit.
    pub prior_s: f64,
    /// Part fits.
    pub parts_s: f64,
    /// Moving the vertices (parts, border, spline, pose).
    pub mesh_s: f64,
}

/// Everything an adaptation produced.
#[derive(Clone, Debug)]
pub struct Adaptation {
    /// The 3D feature points.
    pub points: Vec<PlacedPoint>,
    /// The face's symmetry plane in the rig frame, where one was needed.
    pub symmetry_plane: Option<Plane>,
    /// The rigid fit over all points.
    pub rigid: RigidFit,
    /// The prior fit, where the model has modes and the stage asks for it.
    pub prior: Option<PriorFit>,
    /// One outcome per model part.
    pub parts: Vec<PartOutcome>,
    /// The rigidly placed mesh, rig frame.
    pub rigid_vertices: Vec<Point3<f64>>,
    /// The final mesh (equal to `rigid_vertices` for [`Stage::Rigid`]), rig frame.
    pub vertices: Vec<Point3<f64>>,
    /// Per-feature residuals.
    pub residuals: Vec<FeatureResidual>,
    /// Things the user should know (parts left rigid, clamps, points the
    /// prior distrusts).
    pub warnings: Vec<Warning>,
    /// Time per stage.
    pub timings: Timings,
}

impl Adaptation {
    /// The pose of the final mesh: the prior's where it ran, else the rigid one.
    pub fn pose(&self) -> &Pose {
        self.prior.as_ref().map_or(&self.rigid.pose, |p| &p.pose)
    }

    /// A rig-frame point in the model's own orientation and origin, at the
    /// measured size (rig units): `R^T (p - T)`.
    pub fn to_model_frame(&self, point_in_rig: &Point3<f64>) -> Point3<f64> {
        let pose = self.pose();
        Point3::from(pose.rotation().transpose() * (point_in_rig.coords - pose.translation))
    }
}

/// Why an adaptation failed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum AdaptError {
    /// A view names a feature the model does not have.
    #[error("{view} view: unknown feature {}", crate::io::quoted(name))]
    UnknownFeature {
        /// The view.
        view: View,
        /// The name.
        name: String,
    },
    /// A point could not be triangulated.
    #[error("feature {}: {source}", crate::io::quoted(name))]
    Triangulate {
        /// The feature.
        name: String,
        /// Why.
        source: TriangulateError,
    },
    /// A landmark names a vertex the model lacks, or is not finite.
    #[error(
        "{view} view: landmark {index} (vertex {vertex}) is not usable: the model has {vertices} vertices, and its pixel and deviation must be finite (the deviation positive)"
    )]
    BadLandmark {
        /// The view whose landmark it is.
        view: View,
        /// Its place in the list.
        index: usize,
        /// The vertex it names.
        vertex: u32,
        /// The model's vertex count.
        vertices: usize,
    },
    /// A pixel coordinate is NaN or infinite.
    #[error(
        "{view} view: feature {} has a non-finite coordinate",
        crate::io::quoted(name)
    )]
    NonFinite {
        /// The view.
        view: View,
        /// The feature.
        name: String,
    },
    /// Too few features are seen in both views to place the head.
    #[error(
        "only {0} features are marked in both views; placing the head needs at least three that are not on one line"
    )]
    TooFewPoints(usize),
    /// The points of the features marked in both views lie nearly on one
    /// line (or in one place).
    #[error(
        "the {0} features marked in both views lie nearly on one line in 3D (their breadth is under {min}); mark features across the whole face",
        min = crate::rigid::MIN_BREADTH
    )]
    OnOneLine(usize),
    /// A view's marks lie within a few pixels of each other.
    #[error(
        "{view} view: the marks lie within {spread_px:.3} px of their centre (rms); a face spans at least {min} px",
        min = points::MIN_MARK_SPREAD_PX
    )]
    MarksTooClose {
        /// The view.
        view: View,
        /// Their rms distance from their centre, in pixels.
        spread_px: f64,
    },
    /// The rigid fit failed.
    #[error("rigid fit: {0}")]
    Rigid(#[from] RigidError),
    /// The identity prior's fit failed.
    #[error("identity prior fit: {0}")]
    Prior(RigidError),
}

/// A point whose robust weight in the prior fit is below this is reported
/// as probably misplaced (with the default Cauchy loss: about 4.6 times as
/// far from where the fitted face puts it as a typical point, the robust
/// scale of [`crate::prior::PriorFit::robust_scale`]).
pub const SUSPECT_WEIGHT: f64 = 0.3;

/// A rigid fit onto the mirror image this much better than onto the head
/// itself is reported ([`Warning::Mirrored`]): the example person's marks
/// with right and left swapped fit 15 times better mirrored (rms 0.39 cm
/// against 6.05 cm); as marked, no warning is given.
pub const MIRRORED: f64 = 0.5;

/// [`adapt_with`] with the default options.
pub fn adapt(model: &Model, views: &Views) -> Result<Adaptation, AdaptError> {
    adapt_with(model, views, &AdaptOptions::default())
}

/// The similarity of a pose as an affine map.
fn affine_of(pose: &Pose) -> Affine {
    Affine {
        linear: pose.rotation() * pose.scale,
        offset: pose.translation,
    }
}

/// Adapts `model` to the marks in `views`.
pub fn adapt_with(
    model: &Model,
    views: &Views,
    options: &AdaptOptions,
) -> Result<Adaptation, AdaptError> {
    let t0 = Instant::now();
    let mut warnings: Vec<Warning> = model.warnings.iter().cloned().map(Warning::Model).collect();
    let seen = points::marks(model, views)?;
    let vertices = model.mesh.positions.len();
    for (view, landmarks) in [View::Front, View::Profile]
        .into_iter()
        .zip(&views.landmarks)
    {
        if let Some(bad) = bad_landmark(view, landmarks, vertices) {
            return Err(bad);
        }
    }

    // 1-2. 3D points: triangulated, or placed by the face's symmetry.
    let points::Placed {
        mut placed,
        one_view,
        prelim,
        symmetry_plane,
        mut rigid_s,
    } = points::place(model, views, &seen, options)?;
    let mut points: Vec<PlacedPoint> = placed.iter().flatten().cloned().collect();
    let ids: Vec<usize> = points.iter().map(|p| p.feature).collect();
    let points_s = t0.elapsed().as_secs_f64() - rigid_s;

    // 3. Rigid fit over all points.
    let t2 = Instant::now();
    let rigid = if one_view.is_empty() {
        prelim
    } else {
        points::fit_on(model, &ids, &placed, options)?
    };
    if let Some(mirrored_rms) = points::mirrored_rms(model, &ids, &placed, options)
        && mirrored_rms < MIRRORED * rigid.rms
    {
        warnings.push(Warning::Mirrored {
            rms: rigid.rms,
            mirrored_rms,
        });
    }
    rigid_s += t2.elapsed().as_secs_f64();

    // 3b. The identity prior.
    let t_prior = Instant::now();
    let prior = identity::fit(
        model,
        views,
        &seen,
        &mut points,
        &mut placed,
        &one_view,
        &rigid,
        options,
    )?;
    if let Some(fit) = &prior {
        warnings.extend(identity::warnings(model, views, &seen, &points, fit));
    }
    let prior_s = t_prior.elapsed().as_secs_f64();
    let pose = prior.as_ref().map_or(rigid.pose, |p| p.pose);

    // 4. Parts, in the model frame, on what the prior leaves.
    let t3 = Instant::now();
    let targets_in_model: Vec<Option<Point3<f64>>> = placed
        .iter()
        .map(|p| p.as_ref().map(|p| pose.inverse_apply(&p.point_in_rig)))
        .collect();
    let [part_targets, final_targets] =
        identity::part_targets(model, &points, &targets_in_model, prior.as_ref());
    let (outcomes, maps) = if options.stage == Stage::Full {
        parts::fit_parts(model, &part_targets, options, &mut warnings)
    } else {
        (Vec::new(), vec![Affine::IDENTITY; model.parts.len()])
    };
    let parts_s = t3.elapsed().as_secs_f64();

    // 5. Vertices.
    let t4 = Instant::now();
    let scaled = match (&model.modes, &prior) {
        (Some(modes), Some(fit)) => Some((modes, modes.scaled(&fit.weights))),
        _ => None,
    };
    let (rigid_map, pose_map) = (affine_of(&rigid.pose), affine_of(&pose));
    let input = mesh::MeshInputs {
        rigid_map: &rigid_map,
        pose_map: &pose_map,
        shape: scaled.as_ref().map(|(m, w)| (*m, &w[..])),
        part_targets: &part_targets,
        targets: &final_targets,
        maps: &maps,
    };
    let (rigid_vertices, vertices) = mesh::vertices(model, &input, options, &mut warnings);
    let mesh_s = t4.elapsed().as_secs_f64();

    let residuals = residuals(
        model,
        views,
        &seen,
        &points,
        prior.as_ref(),
        [&rigid_vertices, &vertices],
    );
    warnings.extend(left_behind(model, views, &residuals));
    Ok(Adaptation {
        points,
        symmetry_plane,
        rigid,
        prior,
        parts: outcomes,
        rigid_vertices,
        vertices,
        residuals,
        warnings,
        timings: Timings {
            points_s,
            rigid_s,
            prior_s,
            parts_s,
            mesh_s,
        },
    })
}

/// Each point's distance from its node after each stage, and its final
/// reprojection error.
fn residuals(
    model: &Model,
    views: &Views,
    seen: &points::Seen,
    points: &[PlacedPoint],
    prior: Option<&PriorFit>,
    [rigid_vertices, vertices]: [&[Point3<f64>]; 2],
) -> Vec<FeatureResidual> {
    points
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let v = model.features[p.feature].vertex as usize;
            let px = |slot: usize, view: View| {
                seen[p.feature][slot].and_then(|m| {
                    views
                        .rig
                        .camera(view)
                        .project(&vertices[v])
                        .map(|q| (q - m).norm())
                })
            };
            FeatureResidual {
                feature: p.feature,
                rigid: (rigid_vertices[v] - p.point_in_rig).norm(),
                prior: prior.map(|f| f.residuals[k]),
                robust_weight: prior.map(|f| f.robust_weights[k]),
                full: (vertices[v] - p.point_in_rig).norm(),
                px: [px(0, View::Front), px(1, View::Profile)],
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn landmarks_near_a_users_own_point_give_way_to_it() {
        let head = crate::io::output::shipped_head().expect("the shipped head");
        let model = &head.model;
        let vertex = |name: &str| model.features[model.feature_index(name).unwrap()].vertex;
        let mark = |v: u32| VertexMark {
            vertex: v,
            px: Point2::origin(),
            sd_px: 1.0,
        };
        let landmarks = vec![mark(vertex("chin")), mark(vertex("eye_l_outer"))];
        assert_eq!(landmarks_beside(model, &landmarks, []), landmarks);
        assert_eq!(
            landmarks_beside(model, &landmarks, ["chin"]),
            vec![mark(vertex("eye_l_outer"))]
        );
        // A name the model lacks takes nothing away.
        assert_eq!(landmarks_beside(model, &landmarks, ["tail"]), landmarks);
    }

    #[test]
    fn a_landmark_off_the_model_or_not_finite_is_named_with_its_view() {
        let good = VertexMark {
            vertex: 3,
            px: Point2::new(10.0, 20.0),
            sd_px: 1.5,
        };
        assert!(bad_landmark(View::Profile, &[good, good], 10).is_none());
        for bad in [
            VertexMark { vertex: 10, ..good },
            VertexMark {
                px: Point2::new(f64::NAN, 0.0),
                ..good
            },
            VertexMark { sd_px: 0.0, ..good },
        ] {
            let e = bad_landmark(View::Profile, &[good, bad], 10).expect("refused");
            assert!(
                matches!(
                    e,
                    AdaptError::BadLandmark {
                        view: View::Profile,
                        index: 1,
                        ..
                    }
                ),
                "{e:?}"
            );
            assert!(e.to_string().starts_with("profile view: landmark 1"), "{e}");
        }
    }
}
