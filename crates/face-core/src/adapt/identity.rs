//! Stage 3: the identity prior. The pose and the weights of the model's
//! shape modes are fitted to the 3D points ([`crate::prior`]); the parts
//! then act on what the prior leaves.
use nalgebra::Point3;

use super::VertexMark;
use super::points::{Seen, ray_of};
use super::{
    AdaptError, AdaptOptions, PlacedPoint, Placement, SUSPECT_WEIGHT, Stage, Views, Warning,
};
use crate::camera::{Camera, View};
use crate::model::Model;
use crate::prior::{PriorData, PriorFit, fit_prior, typical_max};
use crate::rigid::RigidFit;
use crate::triangulate::Ray;

/// The prior fit onto `points` and the frontal landmarks (where the model
/// has modes and the options ask for it), starting from the rigid fit; the
/// fit's per-point results list the points, then the landmarks. With `replace_one_view`, the
/// one-view points are placed again at the fitted face's depth and the fit
/// runs once more (`points` and `placed` are updated).
#[allow(clippy::too_many_arguments)]
pub(super) fn fit(
    model: &Model,
    views: &Views,
    seen: &Seen,
    points: &mut [PlacedPoint],
    placed: &mut [Option<PlacedPoint>],
    one_view: &[usize],
    rigid: &RigidFit,
    options: &AdaptOptions,
) -> Result<Option<PriorFit>, AdaptError> {
    let Some(modes) = &model.modes else {
        return Ok(None);
    };
    if options.stage == Stage::Rigid || !options.prior.enabled {
        return Ok(None);
    }
    let ids: Vec<usize> = points.iter().map(|p| p.feature).collect();
    let m = modes.count().min(options.prior.max_modes);
    // The landmarks of both photos, each with the camera that saw it.
    let landmarks: Vec<(&VertexMark, &Camera)> = (views.landmarks[0].iter())
        .map(|l| (l, &views.rig.front))
        .chain(views.landmarks[1].iter().map(|l| (l, &views.rig.profile)))
        .collect();
    let vertices: Vec<u32> = landmarks.iter().map(|(l, _)| l.vertex).collect();
    let mut blocks = model.node_blocks(&ids, m);
    blocks.extend(model.vertex_blocks(&vertices, m));
    let nodes: Vec<_> = (ids.iter().map(|&i| model.node(i)))
        .chain(vertices.iter().map(|&v| model.mesh.positions[v as usize]))
        .collect();
    let sd = options.prior.point_sd * model.size() * rigid.pose.scale;
    // A landmark is a ray: its target is the point of the ray nearest its
    // node, first on the rigid head, then on the fitted face.
    let rays: Vec<Ray> = landmarks
        .iter()
        .map(|(l, camera)| Ray::through(camera, l.px))
        .collect();
    let on_rays = |at: &dyn Fn(usize) -> Point3<f64>| -> Vec<Point3<f64>> {
        rays.iter()
            .enumerate()
            .map(|(j, ray)| ray.closest_point(&at(ids.len() + j)))
            .collect()
    };
    let mut targets: Vec<_> = points.iter().map(|p| p.point_in_rig).collect();
    targets.extend(on_rays(&|k| rigid.pose.apply(&nodes[k])));
    // A point that corrects the detector is the user's word: the robust
    // loss leaves it be, and its marks' disagreement is the found mark's.
    let trusted: Vec<bool> = (points.iter())
        .map(|p| views.corrects_detector(&model.features[p.feature].name))
        .chain(landmarks.iter().map(|_| false))
        .collect();
    // How far a triangulated point is from its two rays, each distance
    // scaled by how sure its mark is (relative to the surer: for marks
    // alike, the larger distance); a landmark's deviation at its depth.
    let mut own_sd: Vec<f64> = (points.iter().zip(&trusted))
        .map(|(p, &held)| match off_rays(views, seen, p) {
            Some(d) if !held => {
                let sd = views.sds(&model.features[p.feature].name);
                let surer = sd[0].min(sd[1]);
                (d[0] * (surer / sd[0])).max(d[1] * (surer / sd[1]))
            }
            _ => 0.0,
        })
        .collect();
    own_sd.extend(
        landmarks
            .iter()
            .zip(&targets[ids.len()..])
            .map(|((l, camera), t)| l.sd_px * camera.point_in_camera(t).z.abs() / camera.fx),
    );
    let first = targets.clone();
    let data = PriorData {
        nodes: &nodes,
        blocks: &blocks,
        modes: m,
        targets: &first,
        own_sd: &own_sd,
        trusted: &trusted,
    };
    let mut fit = fit_prior(&data, &rigid.pose, sd, &options.prior).map_err(AdaptError::Prior)?;
    let replace = options.prior.replace_one_view && !one_view.is_empty();
    if !replace && landmarks.is_empty() {
        return Ok(Some(fit));
    }
    // Once more with the one-view points and the landmarks' targets at the
    // fitted face's depth: what is left of a target's offset is across its
    // ray. (A second round measured no better.)
    let fitted = |k: usize| fit.pose.apply(&data.shaped(k, &fit.weights));
    if replace {
        for (k, p) in points.iter_mut().enumerate() {
            if !one_view.contains(&p.feature) {
                continue;
            }
            p.point_in_rig = ray_of(views, seen, p.feature).closest_point(&fitted(k));
            p.placement = Placement::PriorDepth;
            targets[k] = p.point_in_rig;
            placed[p.feature] = Some(p.clone());
        }
    }
    let moved = on_rays(&fitted);
    targets.splice(ids.len().., moved);
    let data = PriorData {
        targets: &targets,
        ..data
    };
    fit = fit_prior(&data, &fit.pose, sd, &options.prior).map_err(AdaptError::Prior)?;
    Ok(Some(fit))
}

/// How far a point triangulated from both photos lies from the ray of
/// each of its marks (front, profile), rig units; `None` for another point.
fn off_rays(views: &Views, seen: &Seen, p: &PlacedPoint) -> Option<[f64; 2]> {
    let (Placement::BothViews { .. }, [Some(f), Some(q)]) = (&p.placement, seen[p.feature]) else {
        return None;
    };
    let off = |view, px| {
        let ray = Ray::through(views.rig.camera(view), px);
        (ray.closest_point(&p.point_in_rig) - p.point_in_rig).norm()
    };
    Some([off(View::Front, f), off(View::Profile, q)])
}

/// What the user should know about the fit: a face far outside the
/// population, points it distrusts.
pub(super) fn warnings(
    model: &Model,
    views: &Views,
    seen: &Seen,
    points: &[PlacedPoint],
    fit: &PriorFit,
) -> Vec<Warning> {
    let mut out = Vec::new();
    let limit = typical_max(fit.weights.len());
    if fit.mahalanobis > limit {
        out.push(Warning::Atypical {
            norm: fit.mahalanobis,
            limit,
        });
    }
    for (k, p) in points.iter().enumerate() {
        if fit.robust_weights[k] >= SUSPECT_WEIGHT {
            continue;
        }
        let feature = model.features[p.feature].name.clone();
        let trust = fit.robust_weights[k];
        out.push(if fit.own_sd[k] > fit.residuals[k] / 2.0 {
            Warning::MarksDisagree {
                feature,
                apart: off_rays(views, seen, p).map_or(0.0, |d| d[0] + d[1]),
                trust,
            }
        } else {
            Warning::Misplaced {
                feature,
                distance: fit.residuals[k],
                times_typical: fit.residuals[k] / fit.robust_scale,
                trust,
            }
        });
    }
    out
}

/// Per feature (model frame), what the parts and the border act on and
/// where the final node should go. With the prior: what it leaves (each
/// target's offset from the fitted face, scaled by the point's trust) added
/// to the generic node, and to the fitted face's node; else the targets,
/// twice.
pub(super) fn part_targets(
    model: &Model,
    points: &[PlacedPoint],
    targets_in_model: &[Option<Point3<f64>>],
    prior: Option<&PriorFit>,
) -> [Vec<Option<Point3<f64>>>; 2] {
    let Some(fit) = prior else {
        return [targets_in_model.to_vec(), targets_in_model.to_vec()];
    };
    let mut parts = vec![None; targets_in_model.len()];
    let mut finals = parts.clone();
    for (k, p) in points.iter().enumerate() {
        let i = p.feature;
        if let Some(t) = targets_in_model[i] {
            let shaped = fit.nodes[k];
            let kept = (t - shaped) * fit.robust_weights[k];
            parts[i] = Some(model.node(i) + kept);
            finals[i] = Some(shaped + kept);
        }
    }
    [parts, finals]
}
