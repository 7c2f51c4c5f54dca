//! The estimate's least-squares problem: parameters, residuals and their
//! exact Jacobian, and Levenberg-Marquardt on them.
use nalgebra::{DMatrix, DVector, Matrix2x3, Matrix3, Point2, Point3, Vector3};

use super::{EstimateOptions, EstimateState};
use crate::rigid::{euler_rotation, similarity_derivatives};

/// One mark in the problem.
pub(super) struct Mark {
    pub(super) view: usize,
    /// Index into the nodes.
    pub(super) node: usize,
    pub(super) px: Point2<f64>,
    /// Its own standard deviation, pixels (a landmark's scaled by
    /// [`EstimateOptions::landmark_sd_scale`]); `None`:
    /// [`EstimateOptions::mark_sd_px`].
    pub(super) sd_px: Option<f64>,
}

/// The fixed data of a problem.
pub(super) struct Problem<'a> {
    /// The model's feature nodes, then the landmarks' vertices.
    pub(super) nodes: Vec<Point3<f64>>,
    /// How many of `nodes` are features.
    pub(super) features: usize,
    /// `[node][xyz][mode]`, `modes` each.
    pub(super) blocks: Vec<f64>,
    pub(super) modes: usize,
    pub(super) marks: Vec<Mark>,
    pub(super) centres: [[f64; 2]; 2],
    /// Prior on `ln f`: centre and width, per view.
    pub(super) focal_prior: [(f64, f64); 2],
    pub(super) options: &'a EstimateOptions,
    pub(super) point_sd: f64,
}

/// Parameters: per view 3 angles (about the base rotation), 3 translation,
/// `ln f`; then the weights.
#[derive(Clone, Debug)]
pub(super) struct Params {
    pub(super) base: [Matrix3<f64>; 2],
    pub(super) x: DVector<f64>,
}

pub(super) const PER_VIEW: usize = 7;

impl Params {
    pub(super) fn from_state(s: &EstimateState, modes: usize) -> Params {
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

    pub(super) fn state(&self) -> EstimateState {
        let m = self.x.len() - 2 * PER_VIEW;
        EstimateState {
            rotation: [self.rotation(0), self.rotation(1)],
            translation: [self.translation(0), self.translation(1)],
            log_focal: [self.x[6], self.x[PER_VIEW + 6]],
            weights: self.x.rows(2 * PER_VIEW, m).iter().copied().collect(),
        }
    }

    pub(super) fn angles(&self, v: usize) -> [f64; 3] {
        let o = PER_VIEW * v;
        [self.x[o], self.x[o + 1], self.x[o + 2]]
    }
    pub(super) fn rotation(&self, v: usize) -> Matrix3<f64> {
        let [a, b, c] = self.angles(v);
        euler_rotation(a, b, c) * self.base[v]
    }
    pub(super) fn translation(&self, v: usize) -> Vector3<f64> {
        self.x.fixed_rows::<3>(PER_VIEW * v + 3).into_owned()
    }
    pub(super) fn focal(&self, v: usize) -> f64 {
        self.x[PER_VIEW * v + 6].exp()
    }
    pub(super) fn weights(&self) -> nalgebra::DVectorView<'_, f64> {
        self.x.rows(2 * PER_VIEW, self.x.len() - 2 * PER_VIEW)
    }
}

impl Problem<'_> {
    pub(super) fn shaped(&self, i: usize, w: &[f64]) -> Point3<f64> {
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
    pub(super) fn mark_sds(&self, p: &Params) -> Vec<f64> {
        let w: Vec<f64> = p.weights().iter().copied().collect();
        self.marks
            .iter()
            .map(|mk| {
                let z = (p.rotation(mk.view) * self.shaped(mk.node, &w).coords
                    + p.translation(mk.view))
                .z;
                let model = p.focal(mk.view) * self.point_sd / z.abs().max(1e-9);
                mk.sd_px.unwrap_or(self.options.mark_sd_px).hypot(model)
            })
            .collect()
    }

    /// Residuals (and with `jac`, their Jacobian) at `p`. `None` where a
    /// point falls behind its camera.
    pub(super) fn evaluate(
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

impl Problem<'_> {
    /// Which views have marks.
    pub(super) fn seen(&self) -> [bool; 2] {
        [0, 1].map(|v| self.marks.iter().any(|m| m.view == v))
    }
}

/// Levenberg-Marquardt on the free parameters (`free[k]`), normal
/// equations with Marquardt's diagonal scaling. Returns the cost
/// `|r|^2 / 2` at the end and the iterations taken.
pub(super) fn minimise(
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

/// Moves the small angles into the base rotations.
pub(super) fn rebase(p: &mut Params) {
    for v in 0..2 {
        p.base[v] = p.rotation(v);
        for a in 0..3 {
            p.x[PER_VIEW * v + a] = 0.0;
        }
    }
}

/// Cauchy weights of the marks from their current residuals, in units of
/// a robust scale (the median mark's normalised residual, at least 1).
pub(super) fn robust_weights(
    problem: &Problem<'_>,
    p: &Params,
    options: &EstimateOptions,
) -> Vec<f64> {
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
