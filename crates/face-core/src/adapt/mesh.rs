//! Stage 5: every vertex moves. Part nodes follow their part, border nodes
//! the guide spline and the harmonic interpolation of the parts; the prior's
//! shape is added; all are placed by the pose.
use nalgebra::{Point3, Vector3};

use super::{AdaptOptions, Fill, Stage, Warning};
use crate::border::{Affine, Guide, Shape, deform, shaped, transform};
use crate::model::Model;
use crate::spline::{ResidualSpline, SplineLanes};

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

/// What the vertices are made from.
pub(super) struct MeshInputs<'a> {
    /// The pose of the rigid mesh and of the final one (model to rig).
    pub rigid_map: &'a Affine,
    pub pose_map: &'a Affine,
    /// The prior's shape, where it ran.
    pub shape: Option<Shape<'a>>,
    /// Per feature: the targets of the parts and the guide (model frame).
    pub part_targets: &'a [Option<Point3<f64>>],
    /// Per feature: where the final node should go (model frame), for the
    /// residual spline: the target, or with the prior the fitted face's node
    /// plus the trusted part of what it leaves.
    pub targets: &'a [Option<Point3<f64>>],
    /// Each part's map.
    pub maps: &'a [Affine],
}

/// The rigid and the final mesh, rig frame.
pub(super) fn vertices(
    model: &Model,
    input: &MeshInputs<'_>,
    options: &AdaptOptions,
    warnings: &mut Vec<Warning>,
) -> (Vec<Point3<f64>>, Vec<Point3<f64>>) {
    let positions = &model.mesh.positions;
    let nf = model.features.len();
    let (rigid_map, pose_map) = (input.rigid_map, input.pose_map);
    if options.stage == Stage::Rigid || input.shape.is_none() && options.stage == Stage::Prior {
        let mut rigid_vertices = Vec::new();
        transform(positions, pose_map, &mut rigid_vertices);
        let vertices = rigid_vertices.clone();
        return (rigid_vertices, vertices);
    }
    if let (Stage::Prior, Some(shape)) = (options.stage, input.shape) {
        let mut rigid_vertices = Vec::new();
        transform(positions, rigid_map, &mut rigid_vertices);
        return (rigid_vertices, shaped(positions, shape, pose_map));
    }
    let with_target: Vec<usize> = (0..nf).filter(|&i| input.targets[i].is_some()).collect();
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
                input.part_targets,
            );
            if spline.is_none() {
                warnings.push(Warning::NoGuideSpline);
            }
            spline.map(|s| {
                let (w, linear, offset) = s.coefficients();
                let mut weights = vec![Vector3::zeros(); nf];
                for (&i, w) in with_target.iter().zip(w) {
                    weights[i] = *w;
                }
                Guide {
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
        *pose_map
    };
    let mut out = vec![Point3::origin(); positions.len()];
    let mut rigid_vertices = vec![Point3::origin(); positions.len()];
    deform(
        positions,
        &model.owner,
        &model.border,
        input.maps,
        guide.as_ref(),
        input.shape,
        (&then, &mut out),
        Some((rigid_map, &mut rigid_vertices)),
    );
    if options.spline {
        let centres = with_target
            .iter()
            .map(|&i| out[model.features[i].vertex as usize])
            .collect();
        let spline = spline_to_targets(centres, input.targets).map(|s| SplineLanes::new(&s));
        if spline.is_none() {
            warnings.push(Warning::NoResidualSpline);
        }
        for p in &mut out {
            let d = spline.as_ref().map_or(Vector3::zeros(), |s| s.at(p));
            *p = pose_map.apply(&(*p + d));
        }
    }
    (rigid_vertices, out)
}
