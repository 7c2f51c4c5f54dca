//! Stage 4: each face part is centred, turned, stretched and moved back
//! onto its targets (§2.3, eq. 5-9), in the model frame.
use nalgebra::Point3;

use super::{AdaptOptions, PartOutcome, Warning};
use crate::border::Affine;
use crate::model::Model;
use crate::parts::fit_part;

/// Each part's outcome and map (the identity for a part that stays rigid).
pub(super) fn fit_parts(
    model: &Model,
    targets: &[Option<Point3<f64>>],
    options: &AdaptOptions,
    warnings: &mut Vec<Warning>,
) -> (Vec<PartOutcome>, Vec<Affine>) {
    let mut outcomes = Vec::with_capacity(model.parts.len());
    let mut maps = vec![Affine::IDENTITY; model.parts.len()];
    for (k, part) in model.parts.iter().enumerate() {
        let with_target: Vec<usize> = part
            .features
            .iter()
            .copied()
            .filter(|&i| targets[i].is_some())
            .collect();
        if with_target.len() < 3 {
            let (marked, of) = (with_target.len(), part.features.len());
            warnings.push(Warning::PartRigid {
                part: part.name.clone(),
                marked,
                of,
            });
            outcomes.push(PartOutcome::Rigid { marked, of });
            continue;
        }
        let nodes: Vec<_> = with_target.iter().map(|&i| model.node(i)).collect();
        let part_targets: Vec<_> = with_target.iter().filter_map(|&i| targets[i]).collect();
        let fit = fit_part(&nodes, &part_targets, &options.parts);
        for c in &fit.clamped {
            warnings.push(Warning::PartClamped {
                part: part.name.clone(),
                what: c.clone(),
            });
        }
        maps[k] = fit.map;
        outcomes.push(PartOutcome::Fitted(Box::new(fit)));
    }
    (outcomes, maps)
}
