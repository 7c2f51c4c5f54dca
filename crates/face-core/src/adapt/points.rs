//! Stage 1: the marks become 3D points. Features seen in both photos are
//! triangulated; the head is placed on them (a preliminary rigid fit); a
//! feature seen in one photo gets its depth from the face's symmetry.
use nalgebra::{Point2, Point3};

use super::{AdaptError, AdaptOptions, OneViewRule, PlacedPoint, Placement, Views};
use crate::camera::View;
use crate::model::{Model, Side};
use crate::rigid::{RigidError, RigidFit, fit_rigid};
use crate::symmetry::{Plane, SymmetryData, fit_symmetry_plane};
use crate::triangulate::{Ray, triangulate_weighted};

/// Per feature, its mark in the frontal and in the profile photo.
pub(super) type Seen = Vec<[Option<Point2<f64>>; 2]>;

/// The marks of `views` by feature index, checked.
pub(super) fn marks(model: &Model, views: &Views) -> Result<Seen, AdaptError> {
    let mut seen: Seen = vec![[None, None]; model.features.len()];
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
        let marks: Vec<Point2<f64>> = seen.iter().filter_map(|s| s[k]).collect();
        let spread_px = spread(&marks);
        if marks.len() >= 2 && spread_px < MIN_MARK_SPREAD_PX {
            return Err(AdaptError::MarksTooClose { view, spread_px });
        }
    }
    Ok(seen)
}

/// The least spread the marks of a photo must have, in pixels (root mean
/// square distance from their centre; a face in a photo gives a hundred or
/// more).
pub const MIN_MARK_SPREAD_PX: f64 = 4.0;

/// The root mean square distance of `marks` from their centre.
fn spread(marks: &[Point2<f64>]) -> f64 {
    let n = marks.len().max(1) as f64;
    let centre = marks
        .iter()
        .map(|p| p.coords)
        .sum::<nalgebra::Vector2<f64>>()
        / n;
    (marks
        .iter()
        .map(|p| (p.coords - centre).norm_squared())
        .sum::<f64>()
        / n)
        .sqrt()
}

/// The ray of a feature marked in one photo (the frontal one if both).
pub(super) fn ray_of(views: &Views, seen: &Seen, i: usize) -> Ray {
    let (view, px) = if let Some(px) = seen[i][0] {
        (View::Front, px)
    } else {
        (View::Profile, seen[i][1].unwrap_or(Point2::origin()))
    };
    Ray::through(views.rig.camera(view), px)
}

/// The rigid fit of the nodes of features `ids` onto their placed points.
pub(super) fn fit_on(
    model: &Model,
    ids: &[usize],
    placed: &[Option<PlacedPoint>],
    options: &AdaptOptions,
) -> Result<RigidFit, AdaptError> {
    let nodes: Vec<_> = ids.iter().map(|&i| model.node(i)).collect();
    let targets: Vec<_> = ids
        .iter()
        .filter_map(|&i| placed[i].as_ref().map(|p| p.point_in_rig))
        .collect();
    fit_rigid(&nodes, &targets, &[], &options.rigid).map_err(|e| match e {
        RigidError::TooFewPoints(_) => AdaptError::TooFewPoints(ids.len()),
        RigidError::Degenerate => AdaptError::OnOneLine(ids.len()),
        e => AdaptError::Rigid(e),
    })
}

/// The rms of the rigid fit of features `ids` with each feature's node
/// swapped for its mirror's (`None` where no feature has one, or the fit
/// fails).
pub(super) fn mirrored_rms(
    model: &Model,
    ids: &[usize],
    placed: &[Option<PlacedPoint>],
    options: &AdaptOptions,
) -> Option<f64> {
    if !ids.iter().any(|&i| model.mirror[i].is_some()) {
        return None;
    }
    let nodes: Vec<_> = ids
        .iter()
        .map(|&i| model.node(model.mirror[i].unwrap_or(i)))
        .collect();
    let targets: Vec<_> = ids
        .iter()
        .filter_map(|&i| placed[i].as_ref().map(|p| p.point_in_rig))
        .collect();
    fit_rigid(&nodes, &targets, &[], &options.rigid)
        .ok()
        .map(|f| f.rms)
}

/// The 3D points of stage 1.
pub(super) struct Placed {
    /// Per feature, its point (`None`: not marked).
    pub placed: Vec<Option<PlacedPoint>>,
    /// Features marked in one photo only.
    pub one_view: Vec<usize>,
    /// The rigid fit onto the triangulated points alone.
    pub prelim: RigidFit,
    /// The face's symmetry plane, where one-view points needed it.
    pub symmetry_plane: Option<Plane>,
    /// Seconds in `prelim`.
    pub rigid_s: f64,
}

/// Every marked point from one photo: on its ray, at the depth of `head`'s
/// node.
fn one_photo(
    model: &Model,
    views: &Views,
    seen: &Seen,
    head: &[Point3<f64>],
    options: &AdaptOptions,
) -> Result<Placed, AdaptError> {
    let nf = model.features.len();
    let mut placed: Vec<Option<PlacedPoint>> = vec![None; nf];
    for i in (0..nf).filter(|&i| seen[i][0].is_some() || seen[i][1].is_some()) {
        placed[i] = Some(PlacedPoint {
            feature: i,
            point_in_rig: ray_of(views, seen, i).closest_point(&head[i]),
            placement: Placement::PriorDepth,
        });
    }
    let ids: Vec<usize> = (0..nf).filter(|&i| placed[i].is_some()).collect();
    let t = std::time::Instant::now();
    let prelim = fit_on(model, &ids, &placed, options)?;
    Ok(Placed {
        placed,
        one_view: Vec::new(),
        prelim,
        symmetry_plane: None,
        rigid_s: t.elapsed().as_secs_f64(),
    })
}

/// Triangulates, places the head, and places the one-view points.
pub(super) fn place(
    model: &Model,
    views: &Views,
    seen: &Seen,
    options: &AdaptOptions,
) -> Result<Placed, AdaptError> {
    let nf = model.features.len();
    let mut placed: Vec<Option<PlacedPoint>> = vec![None; nf];
    for i in 0..nf {
        if let [Some(f), Some(p)] = seen[i] {
            let name = &model.features[i].name;
            let t = triangulate_weighted(&views.rig, f, p, views.sds(name)).map_err(|source| {
                AdaptError::Triangulate {
                    name: name.clone(),
                    source,
                }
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
        return match &options.one_photo_head {
            Some(head) if head.len() == nf => one_photo(model, views, seen, head, options),
            _ => Err(AdaptError::TooFewPoints(both.len())),
        };
    }
    let t1 = std::time::Instant::now();
    let prelim = fit_on(model, &both, &placed, options)?;
    let rigid_s = t1.elapsed().as_secs_f64();

    let one_view: Vec<usize> = (0..nf)
        .filter(|&i| placed[i].is_none() && (seen[i][0].is_some() || seen[i][1].is_some()))
        .collect();
    let mut symmetry_plane = None;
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
                        (_, Some(j)) if placed[j].is_none() && one_view.contains(&j) => data
                            .point_and_ray
                            .push((p.point_in_rig, ray_of(views, seen, j))),
                        _ => {}
                    }
                }
                Some(fit_symmetry_plane(initial, &data))
            }
            (plane, _) => plane,
        };
        symmetry_plane = plane.filter(|_| options.one_view != OneViewRule::ModelDepth);
        for &i in &one_view {
            let ray = ray_of(views, seen, i);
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
    Ok(Placed {
        placed,
        one_view,
        prelim,
        symmetry_plane,
        rigid_s,
    })
}
