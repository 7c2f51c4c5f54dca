//! The estimate at its optimum: the rig, the uncertainties and the
//! warnings.
use nalgebra::{DVector, Isometry3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};

use super::problem::{PER_VIEW, Params, Problem};
use super::{CameraEstimate, EstimateInput, EstimateWarning, RigEstimate, SizeSource};
use crate::camera::{Camera, Rig, View};
use crate::model::{Model, rms_radius};

/// Above this standard deviation of the angle between the views (degrees)
/// the estimate says the angle is poorly determined: a full set of marks
/// on the phone scenes gives 1 to 2 degrees, a profile whose marks are
/// nearly all on the midline about 10.
const MAX_TURN_SD_DEG: f64 = 5.0;

pub(super) fn summarise(
    model: &Model,
    input: &EstimateInput<'_>,
    problem: &Problem<'_>,
    p: &Params,
    rho: &[f64],
    starts: usize,
    iterations: usize,
) -> RigEstimate {
    let w: Vec<f64> = p.weights().iter().copied().collect();
    let shaped: Vec<Point3<f64>> = (0..problem.features)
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
    // Over the free parameters (a view without marks holds its camera).
    let free = super::free_params(problem, input);
    let idx: Vec<usize> = (0..free.len()).filter(|&k| free[k]).collect();
    let cov = j
        .and_then(|j| {
            let jf = j.select_columns(&idx);
            jf.tr_mul(&jf).try_inverse()
        })
        .map(|c| {
            let mut full = nalgebra::DMatrix::zeros(p.x.len(), p.x.len());
            for (a, &ka) in idx.iter().enumerate() {
                for (b, &kb) in idx.iter().enumerate() {
                    full[(ka, kb)] = c[(a, b)];
                }
            }
            full * chi.max(1.0)
        });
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
    let count = problem.features;
    let c0 = problem.nodes[..count]
        .iter()
        .map(|p| p.coords)
        .sum::<Vector3<f64>>()
        / count as f64;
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
    let size_now = rms_radius(&shaped);
    let size = size_now / model.size() * scale;
    // d size / d w_k = sum_i (p_i - c) . B_ik / (n size): the centroid's
    // own change sums to zero against the offsets.
    let size_grad = {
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
        grad / (count as f64 * size_now)
    };
    let size_sd = match size_from {
        SizeSource::KnownLength => 0.0,
        SizeSource::Prior => sd_of_gradient(&size_grad) / size_now,
    };
    // The population's spread of sizes (weights of unit variance).
    let population_sd = size_grad.norm() / size_now;
    let all: Vec<usize> = (0..p.x.len()).collect();
    // The fitted head in the rig frame (the front camera's, rig units).
    let head: Vec<Point3<f64>> = shaped
        .iter()
        .map(|q| Point3::from((r1 * q.coords + t1) * g))
        .collect();
    let cameras: [CameraEstimate; 2] = std::array::from_fn(|v| {
        let marks: Vec<usize> = (0..problem.marks.len())
            .filter(|&k| problem.marks[k].view == v && problem.marks[k].node < count)
            .collect();
        let cam = rig.camera(if v == 0 { View::Front } else { View::Profile });
        let sq: f64 = marks
            .iter()
            .map(|&k| {
                let mk = &problem.marks[k];
                cam.project(&head[mk.node])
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
    let seen = problem.seen();
    let mut warnings = Vec::new();
    for (v, view) in [View::Front, View::Profile].into_iter().enumerate() {
        if !seen[v] {
            warnings.push(EstimateWarning::OneView {
                seen: if v == 0 { View::Profile } else { View::Front },
            });
            continue;
        }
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
    let angle_sd_deg = sd_of(&angle, &[0, 1, 2, PER_VIEW, PER_VIEW + 1, PER_VIEW + 2]);
    if seen == [true, true] && angle_deg < 45.0 {
        warnings.push(EstimateWarning::NarrowViews { degrees: angle_deg });
    }
    if seen == [true, true] && angle_sd_deg > MAX_TURN_SD_DEG {
        warnings.push(EstimateWarning::UncertainTurn {
            sd_deg: angle_sd_deg,
        });
    }
    if size_from == SizeSource::Prior {
        warnings.push(EstimateWarning::SizeFromPrior { sd: size_sd });
    } else if scale.ln().abs() > 4.0 * population_sd.max(0.01) {
        warnings.push(EstimateWarning::ImplausibleLength { size: scale });
    }
    RigEstimate {
        rig,
        cameras,
        angle_deg,
        angle_sd_deg,
        size,
        size_sd,
        size_from,
        head,
        seen,
        weights: w,
        warnings,
        state: p.state(),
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
