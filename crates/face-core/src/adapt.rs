//! The whole method in one call: views -> 3D points -> rigid pose ->
//! per-part transforms -> mesh.
use std::collections::BTreeMap;
use std::time::Instant;

use nalgebra::{Point2, Point3, Vector3};

use crate::border::{Affine, deform};
use crate::camera::{Rig, View};
use crate::model::{Model, Side};
use crate::parts::{PartFit, PartOptions, fit_part};
use crate::prior::{PriorData, PriorFit, PriorOptions, fit_prior};
use crate::rigid::{Pose, RigidError, RigidFit, RigidOptions, fit_rigid};
use crate::spline::ResidualSpline;
use crate::symmetry::{Plane, SymmetryData, fit_symmetry_plane};
use crate::triangulate::{Ray, TriangulateError, triangulate};

/// The user's marks on the two photos, and the cameras that took them.
#[derive(Clone, Debug, PartialEq)]
pub struct Views {
    /// The cameras.
    pub rig: Rig,
    /// Feature name -> pixel in the frontal photo.
    pub front: BTreeMap<String, Point2<f64>>,
    /// Feature name -> pixel in the profile photo.
    pub profile: BTreeMap<String, Point2<f64>>,
}

impl Views {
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

/// The tangent (first-order) map of the guide spline at each part's centre
/// of feature nodes: the part's displacement minus this is what the
/// harmonic interpolation spreads.
fn part_tangents(model: &Model, spline: &ResidualSpline) -> Vec<Affine> {
    (0..model.parts.len())
        .map(|k| {
            let c = model.part_centre(k);
            let j = spline.jacobian(&c);
            Affine {
                linear: j,
                offset: spline.at(&c) - j * c.coords,
            }
        })
        .collect()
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
    /// The part stayed rigid; why.
    Rigid(String),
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
    /// Things the user should know (parts left rigid, clamps).
    pub warnings: Vec<String>,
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
    #[error("{view} view: unknown feature '{name}'")]
    UnknownFeature {
        /// The view.
        view: View,
        /// The name.
        name: String,
    },
    /// A point could not be triangulated.
    #[error("feature '{name}': {source}")]
    Triangulate {
        /// The feature.
        name: String,
        /// Why.
        source: TriangulateError,
    },
    /// A pixel coordinate is NaN or infinite.
    #[error("{view} view: feature '{name}' has a non-finite coordinate")]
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
    /// The rigid fit failed.
    #[error("rigid fit: {0}")]
    Rigid(#[from] RigidError),
}

/// A point whose robust weight in the prior fit is below this is reported
/// as probably misplaced (with the default Cauchy loss: about 4.6 times as
/// far from where the fitted face puts it as the median point).
pub const SUSPECT_WEIGHT: f64 = 0.3;

/// The similarity of a pose as an affine map.
fn affine_of(pose: &Pose) -> Affine {
    Affine {
        linear: pose.rotation() * pose.scale,
        offset: pose.translation,
    }
}

/// The modes at the nodes of features `ids`, the first `m` of each:
/// `[point][xyz][mode]`, as [`PriorData`] takes them.
fn node_blocks(model: &Model, ids: &[usize], m: usize) -> Vec<f64> {
    let all = model.modes.as_ref().map_or(0, |x| x.count());
    ids.iter()
        .flat_map(|&i| (0..3).map(move |a| (i, a)))
        .flat_map(|(i, a)| {
            let at = (3 * i + a) * all;
            model.node_modes[at..at + m].iter().copied()
        })
        .collect()
}

/// [`adapt_with`] with the default options.
pub fn adapt(model: &Model, views: &Views) -> Result<Adaptation, AdaptError> {
    adapt_with(model, views, &AdaptOptions::default())
}

/// Adapts `model` to the marks in `views`.
pub fn adapt_with(
    model: &Model,
    views: &Views,
    options: &AdaptOptions,
) -> Result<Adaptation, AdaptError> {
    let t0 = Instant::now();
    let mut warnings = model.warnings.clone();
    let nf = model.features.len();
    let mut seen: Vec<[Option<Point2<f64>>; 2]> = vec![[None, None]; nf];
    for (k, view) in [View::Front, View::Profile].into_iter().enumerate() {
        for (name, px) in views.points(view) {
            let i = model
                .feature_index(name)
                .ok_or_else(|| AdaptError::UnknownFeature {
                    view,
                    name: name.clone(),
                })?;
            if !(px.x.is_finite() && px.y.is_finite()) {
                return Err(AdaptError::NonFinite {
                    view,
                    name: name.clone(),
                });
            }
            seen[i][k] = Some(*px);
        }
    }

    // 1. Triangulate what both views see.
    let mut placed: Vec<Option<PlacedPoint>> = vec![None; nf];
    for i in 0..nf {
        if let [Some(f), Some(p)] = seen[i] {
            let t = triangulate(&views.rig, f, p).map_err(|source| AdaptError::Triangulate {
                name: model.features[i].name.clone(),
                source,
            })?;
            placed[i] = Some(PlacedPoint {
                feature: i,
                point_in_rig: t.point_in_rig,
                placement: Placement::BothViews {
                    residual_px: t.residual_px,
                },
            });
        }
    }
    let both: Vec<usize> = (0..nf).filter(|&i| placed[i].is_some()).collect();
    if both.len() < 3 {
        return Err(AdaptError::TooFewPoints(both.len()));
    }
    let t1 = Instant::now();
    let fit_on = |ids: &[usize], placed: &[Option<PlacedPoint>]| {
        let nodes: Vec<_> = ids.iter().map(|&i| model.node(i)).collect();
        let targets: Vec<_> = ids
            .iter()
            .filter_map(|&i| placed[i].as_ref().map(|p| p.point_in_rig))
            .collect();
        fit_rigid(&nodes, &targets, &[], &options.rigid).map_err(|e| match e {
            RigidError::Degenerate | RigidError::TooFewPoints(_) => {
                AdaptError::TooFewPoints(ids.len())
            }
            e => AdaptError::Rigid(e),
        })
    };
    let prelim = fit_on(&both, &placed)?;
    let mut rigid_s = t1.elapsed().as_secs_f64();

    // 2. Points seen in one view only.
    let one_view: Vec<usize> = (0..nf)
        .filter(|&i| placed[i].is_none() && (seen[i][0].is_some() || seen[i][1].is_some()))
        .collect();
    let mut symmetry_plane = None;
    let ray_of = |i: usize| {
        let (view, px) = if let Some(px) = seen[i][0] {
            (View::Front, px)
        } else {
            (View::Profile, seen[i][1].unwrap_or(Point2::origin()))
        };
        Ray::through(views.rig.camera(view), px)
    };
    if !one_view.is_empty() {
        let pose = prelim.pose;
        let plane = model
            .symmetry_plane
            .map(|p| p.transformed(&pose.rotation(), pose.scale, &pose.translation));
        let plane = match (plane, options.one_view) {
            (Some(initial), OneViewRule::Symmetric) => {
                let mut data = SymmetryData::default();
                for i in 0..nf {
                    let Some(p) = &placed[i] else { continue };
                    match (model.features[i].side, model.mirror[i]) {
                        (Side::Mid, _) => data.midline.push(p.point_in_rig),
                        (Side::Right, Some(j)) if placed[j].is_some() => data.pairs.push((
                            p.point_in_rig,
                            placed[j]
                                .as_ref()
                                .map_or(p.point_in_rig, |q| q.point_in_rig),
                        )),
                        (_, Some(j)) if placed[j].is_none() && one_view.contains(&j) => {
                            data.point_and_ray.push((p.point_in_rig, ray_of(j)))
                        }
                        _ => {}
                    }
                }
                Some(fit_symmetry_plane(initial, &data))
            }
            (plane, _) => plane,
        };
        symmetry_plane = plane.filter(|_| options.one_view != OneViewRule::ModelDepth);
        for &i in &one_view {
            let ray = ray_of(i);
            let model_depth = || ray.closest_point(&pose.apply(&model.node(i)));
            let (point_in_rig, placement) =
                match (symmetry_plane, model.features[i].side, model.mirror[i]) {
                    (Some(plane), Side::Mid, _) => match plane.intersect(&ray) {
                        Some(p) => (p, Placement::Midplane),
                        None => (model_depth(), Placement::ModelDepth),
                    },
                    (Some(plane), _, Some(j))
                        if matches!(
                            placed[j].as_ref().map(|p| &p.placement),
                            Some(Placement::BothViews { .. })
                        ) =>
                    {
                        let counterpart = placed[j]
                            .as_ref()
                            .map_or(Point3::origin(), |p| p.point_in_rig);
                        (
                            ray.closest_point(&plane.reflect(&counterpart)),
                            Placement::Mirrored {
                                counterpart: model.features[j].name.clone(),
                            },
                        )
                    }
                    _ => (model_depth(), Placement::ModelDepth),
                };
            placed[i] = Some(PlacedPoint {
                feature: i,
                point_in_rig,
                placement,
            });
        }
    }
    let mut points: Vec<PlacedPoint> = placed.iter().flatten().cloned().collect();
    let ids: Vec<usize> = points.iter().map(|p| p.feature).collect();
    let points_s = t0.elapsed().as_secs_f64() - rigid_s;

    // 3. Rigid fit over all points.
    let t2 = Instant::now();
    let rigid = if one_view.is_empty() {
        prelim
    } else {
        fit_on(&ids, &placed)?
    };
    rigid_s += t2.elapsed().as_secs_f64();
    let rigid_map = affine_of(&rigid.pose);

    // 3b. The identity prior.
    let t_prior = Instant::now();
    let prior = match &model.modes {
        Some(modes) if options.stage != Stage::Rigid && options.prior.enabled => {
            let m = modes.count().min(options.prior.max_modes);
            let blocks = node_blocks(model, &ids, m);
            let nodes: Vec<_> = ids.iter().map(|&i| model.node(i)).collect();
            let sd = options.prior.point_sd * model.size() * rigid.pose.scale;
            let targets: Vec<_> = points.iter().map(|p| p.point_in_rig).collect();
            // How far a triangulated point is from its two rays.
            let own_sd: Vec<f64> = points
                .iter()
                .map(|p| match (&p.placement, seen[p.feature]) {
                    (Placement::BothViews { .. }, [Some(f), Some(q)]) => {
                        let off = |view, px| {
                            let ray = Ray::through(views.rig.camera(view), px);
                            (ray.closest_point(&p.point_in_rig) - p.point_in_rig).norm()
                        };
                        off(View::Front, f).max(off(View::Profile, q))
                    }
                    _ => 0.0,
                })
                .collect();
            let data = PriorData {
                nodes: &nodes,
                blocks: &blocks,
                modes: m,
                targets: &targets,
                own_sd: &own_sd,
            };
            let mut fit = fit_prior(&data, &rigid.pose, sd, &options.prior)?;
            if options.prior.replace_one_view && !one_view.is_empty() {
                let mut targets = targets.clone();
                for (k, p) in points.iter_mut().enumerate() {
                    if !one_view.contains(&p.feature) {
                        continue;
                    }
                    let node = fit.pose.apply(&data.shaped(k, &fit.weights));
                    p.point_in_rig = ray_of(p.feature).closest_point(&node);
                    p.placement = Placement::PriorDepth;
                    targets[k] = p.point_in_rig;
                    placed[p.feature] = Some(p.clone());
                }
                let data = PriorData {
                    targets: &targets,
                    ..data
                };
                fit = fit_prior(&data, &fit.pose, sd, &options.prior)?;
            }
            Some(fit)
        }
        _ => None,
    };
    if let Some(fit) = &prior {
        let limit = crate::prior::typical_max(fit.weights.len());
        if fit.mahalanobis > limit {
            warnings.push(format!(
                "the fitted face is far outside the population of the model's shape modes (Mahalanobis norm {:.1}; 99.9 % of faces are below {limit:.1}): check the marks and the camera",
                fit.mahalanobis
            ));
        }
        for (k, p) in points.iter().enumerate() {
            if fit.robust_weights[k] >= SUSPECT_WEIGHT {
                continue;
            }
            let name = &model.features[p.feature].name;
            let trust = 100.0 * fit.robust_weights[k];
            warnings.push(if fit.own_sd[k] > fit.residuals[k] / 2.0 {
                format!(
                    "feature '{name}': its marks in the two photos disagree (their rays pass {:.3} rig units apart): probably misplaced in one of them, so it counts {trust:.0} %",
                    2.0 * fit.own_sd[k]
                )
            } else {
                format!(
                    "feature '{name}' lies {:.3} (rig units) from where the fitted face puts it, {:.1} times the median point: probably misplaced, so it counts {trust:.0} % (check it in the photos)",
                    fit.residuals[k],
                    fit.residuals[k] / fit.robust_scale,
                )
            });
        }
    }
    let prior_s = t_prior.elapsed().as_secs_f64();
    let pose = prior.as_ref().map_or(rigid.pose, |p| p.pose);
    let pose_map = affine_of(&pose);

    // 4. Parts, in the model frame.
    let t3 = Instant::now();
    let targets_in_model: Vec<Option<Point3<f64>>> = placed
        .iter()
        .map(|p| p.as_ref().map(|p| pose.inverse_apply(&p.point_in_rig)))
        .collect();
    // What the parts and the border act on: with the prior, what it leaves
    // (each target's offset from the fitted face, scaled by the point's
    // robust weight), added to the generic node; else the targets.
    let part_targets: Vec<Option<Point3<f64>>> = match &prior {
        None => targets_in_model.clone(),
        Some(fit) => {
            let mut out = vec![None; nf];
            let m = fit.weights.len();
            let blocks = node_blocks(model, &ids, m);
            let nodes: Vec<_> = ids.iter().map(|&i| model.node(i)).collect();
            let data = PriorData {
                nodes: &nodes,
                blocks: &blocks,
                modes: m,
                targets: &[],
                own_sd: &[],
            };
            for (k, &i) in ids.iter().enumerate() {
                if let Some(t) = targets_in_model[i] {
                    let left = t - data.shaped(k, &fit.weights);
                    out[i] = Some(model.node(i) + left * fit.robust_weights[k]);
                }
            }
            out
        }
    };
    let mut outcomes = Vec::with_capacity(model.parts.len());
    let mut maps = vec![Affine::IDENTITY; model.parts.len()];
    if options.stage == Stage::Full {
        for (k, part) in model.parts.iter().enumerate() {
            let with_target: Vec<usize> = part
                .features
                .iter()
                .copied()
                .filter(|&i| part_targets[i].is_some())
                .collect();
            if with_target.len() < 3 {
                let msg = format!(
                    "part '{}' stays rigid: {} of its {} feature points are marked (it needs three)",
                    part.name,
                    with_target.len(),
                    part.features.len()
                );
                warnings.push(msg.clone());
                outcomes.push(PartOutcome::Rigid(msg));
                continue;
            }
            let nodes: Vec<_> = with_target.iter().map(|&i| model.node(i)).collect();
            let targets: Vec<_> = with_target
                .iter()
                .filter_map(|&i| part_targets[i])
                .collect();
            let fit = fit_part(&nodes, &targets, &options.parts);
            for c in &fit.clamped {
                warnings.push(format!("part '{}': {c}", part.name));
            }
            maps[k] = fit.map;
            outcomes.push(PartOutcome::Fitted(Box::new(fit)));
        }
    }
    let parts_s = t3.elapsed().as_secs_f64();

    // 5. Vertices.
    let t4 = Instant::now();
    let positions = &model.mesh.positions;
    let prior_shape = match (&model.modes, &prior) {
        (Some(modes), Some(fit)) => Some((modes, modes.scaled(&fit.weights))),
        _ => None,
    };
    let prior_shape = prior_shape.as_ref().map(|(m, w)| (*m, &w[..]));
    let (rigid_vertices, vertices) = if options.stage == Stage::Rigid
        || prior_shape.is_none() && options.stage == Stage::Prior
    {
        let mut rigid_vertices = Vec::new();
        crate::border::transform(positions, &pose_map, &mut rigid_vertices);
        let vertices = rigid_vertices.clone();
        (rigid_vertices, vertices)
    } else if let (Stage::Prior, Some(shape)) = (options.stage, prior_shape) {
        let mut rigid_vertices = Vec::new();
        crate::border::transform(positions, &rigid_map, &mut rigid_vertices);
        (
            rigid_vertices,
            crate::border::shaped(positions, shape, &pose_map),
        )
    } else {
        let with_target: Vec<usize> = (0..nf).filter(|&i| targets_in_model[i].is_some()).collect();
        // A spline taking the given positions of the marked feature nodes onto their targets.
        let spline_to_targets = |centres: Vec<Point3<f64>>, targets: &[Option<Point3<f64>>]| {
            let moves: Vec<Vector3<f64>> = with_target
                .iter()
                .zip(&centres)
                .filter_map(|(&i, c)| targets[i].map(|t| t - c))
                .collect();
            ResidualSpline::fit(&centres, &moves)
        };
        // The guide: a spline through the feature displacements of the generic model.
        let guide = match options.fill {
            Fill::Harmonic => None,
            Fill::SplineGuided => {
                let spline = spline_to_targets(
                    with_target.iter().map(|&i| model.node(i)).collect(),
                    &part_targets,
                );
                if spline.is_none() {
                    warnings
                        .push("the guide spline could not be fitted: harmonic fill used".into());
                }
                spline.map(|s| {
                    let (w, linear, offset) = s.coefficients();
                    let mut weights = vec![Vector3::zeros(); nf];
                    for (&i, w) in with_target.iter().zip(w) {
                        weights[i] = *w;
                    }
                    crate::border::Guide {
                        weights,
                        affine: Affine { linear, offset },
                        tangents: part_tangents(model, &s),
                    }
                })
            }
        };
        let then = if options.spline {
            Affine::IDENTITY
        } else {
            pose_map
        };
        let mut out = vec![Point3::origin(); positions.len()];
        let mut rigid_vertices = vec![Point3::origin(); positions.len()];
        deform(
            positions,
            &model.owner,
            &model.border,
            &maps,
            guide.as_ref(),
            prior_shape,
            (&then, &mut out),
            Some((&rigid_map, &mut rigid_vertices)),
        );
        if options.spline {
            let centres = with_target
                .iter()
                .map(|&i| out[model.features[i].vertex as usize])
                .collect();
            let spline = spline_to_targets(centres, &targets_in_model)
                .map(|s| crate::spline::SplineLanes::new(&s));
            if spline.is_none() {
                warnings.push("the residual spline could not be fitted; skipped".into());
            }
            for p in &mut out {
                let d = spline.as_ref().map_or(Vector3::zeros(), |s| s.at(p));
                *p = pose_map.apply(&(*p + d));
            }
        }
        (rigid_vertices, out)
    };
    let mesh_s = t4.elapsed().as_secs_f64();

    let residuals = points
        .iter()
        .map(|p| {
            let v = model.features[p.feature].vertex as usize;
            let px = |k: usize, view: View| {
                seen[p.feature][k].and_then(|m| {
                    views
                        .rig
                        .camera(view)
                        .project(&vertices[v])
                        .map(|q| (q - m).norm())
                })
            };
            let k = ids.iter().position(|&i| i == p.feature);
            FeatureResidual {
                feature: p.feature,
                rigid: (rigid_vertices[v] - p.point_in_rig).norm(),
                prior: prior.as_ref().zip(k).map(|(f, k)| f.residuals[k]),
                robust_weight: prior.as_ref().zip(k).map(|(f, k)| f.robust_weights[k]),
                full: (vertices[v] - p.point_in_rig).norm(),
                px: [px(0, View::Front), px(1, View::Profile)],
            }
        })
        .collect();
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
