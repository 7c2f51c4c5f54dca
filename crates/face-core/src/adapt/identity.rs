//! Stage 3: the identity prior. The pose and the weights of the model's
//! shape modes are fitted to the 3D points ([`crate::prior`]); the parts
//! then act on what the prior leaves.
use nalgebra::Point3;

use super::points::{Seen, ray_of};
use super::{
    AdaptError, AdaptOptions, PlacedPoint, Placement, SUSPECT_WEIGHT, Stage, Views, Warning,
};
use crate::camera::View;
use crate::model::Model;
use crate::prior::{PriorData, PriorFit, fit_prior, typical_max};
use crate::rigid::RigidFit;
use crate::triangulate::Ray;

/// The prior fit onto `points` (where the model has modes and the options
/// ask for it), starting from the rigid fit. With `replace_one_view`, the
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
    let blocks = model.node_blocks(&ids, m);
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
    let mut fit = fit_prior(&data, &rigid.pose, sd, &options.prior).map_err(AdaptError::Prior)?;
    if options.prior.replace_one_view && !one_view.is_empty() {
        let mut targets = targets.clone();
        for (k, p) in points.iter_mut().enumerate() {
            if !one_view.contains(&p.feature) {
                continue;
            }
            let node = fit.pose.apply(&data.shaped(k, &fit.weights));
            p.point_in_rig = ray_of(views, seen, p.feature).closest_point(&node);
            p.placement = Placement::PriorDepth;
            targets[k] = p.point_in_rig;
            placed[p.feature] = Some(p.clone());
        }
        let data = PriorData {
            targets: &targets,
            ..data
        };
        fit = fit_prior(&data, &fit.pose, sd, &options.prior).map_err(AdaptError::Prior)?;
    }
    Ok(Some(fit))
}

/// What the user should know about the fit: a face far outside the
/// population, points it distrusts.
pub(super) fn warnings(model: &Model, points: &[PlacedPoint], fit: &PriorFit) -> Vec<Warning> {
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
                apart: 2.0 * fit.own_sd[k],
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
