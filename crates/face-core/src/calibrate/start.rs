//! Where the estimate starts: each view posed alone with the mean head from
//! several focal lengths.
use nalgebra::{DVector, Matrix3, Vector3};

use super::problem::{Mark, PER_VIEW, Params, Problem, minimise, rebase};
use super::{EstimateError, EstimateInput};
use crate::camera::{ProfileSide, View};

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

/// The robust start: each view posed alone with the mean head from several
/// focal lengths; each pair refined jointly with the mean head; the best.
pub(super) fn start(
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
    let seen = problem.seen();
    let mean_only: Vec<bool> = (0..n)
        .map(|k| {
            k < 2 * PER_VIEW
                && seen[k / PER_VIEW]
                && !(k % PER_VIEW == 6 && input.cameras[k / PER_VIEW].locked)
        })
        .collect();
    for s in 0..count {
        let mut p = Params {
            base: [
                facing(View::Front, input.side),
                facing(View::Profile, input.side),
            ],
            x: DVector::zeros(n),
        };
        for v in (0..2).filter(|&v| seen[v]) {
            let f = focals[v][s.min(focals[v].len() - 1)];
            let t = initial_pose(problem, v, &p.base[v], f);
            p.x.fixed_rows_mut::<3>(PER_VIEW * v + 3).copy_from(&t);
            p.x[PER_VIEW * v + 6] = f.ln();
        }
        // A photo without marks: a nominal camera as far from the head, with
        // the other's lens (held; nothing measures it).
        for v in (0..2).filter(|&v| !seen[v]) {
            let o = 1 - v;
            let t = Vector3::new(0.0, 0.0, p.translation(o).norm());
            p.x.fixed_rows_mut::<3>(PER_VIEW * v + 3).copy_from(&t);
            p.x[PER_VIEW * v + 6] = p.x[PER_VIEW * o + 6];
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
