//! The identity prior: the similarity pose and the weights of the model's
//! shape modes, fitted jointly to the 3D feature points.
//!
//! A point `t_i` is explained by its node moved by the modes and placed by
//! the pose, `q_i = s R (n_i + B_i w) + T`; the weights have the modes' own
//! Gaussian prior `w_k ~ N(0, 1)` and a point's error is Gaussian with
//! standard deviation `sd_i` (`sd`, and a point's own uncertainty in
//! quadrature). The MAP estimate minimises
//!
//! `sum_i rho_i |q_i - t_i|^2 / sd_i^2 + sum_k w_k^2`
//!
//! over the seven pose parameters of [`crate::rigid`] and the weights. The
//! cost is quadratic in the weights for a fixed pose, so they are solved in
//! closed form inside every evaluation (variable projection) and
//! Levenberg-Marquardt runs on the pose alone, from the rigid fit, with the
//! exact Jacobian of the projected residuals (see [`fit_prior`]). `rho_i`
//! are the weights of a robust loss (Huber or Cauchy), found by iteratively
//! reweighted least squares, so that one point far from where the face puts
//! it is trusted less and pulls the face little.
use std::cell::RefCell;
use std::rc::Rc;

use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::{Cholesky, DMatrix, Dyn, OMatrix, OVector, Owned, Point3, U7, Vector3};

use crate::rigid::{Pose, RigidError, largest_change, similarity_derivatives};

/// The robust loss on a point's distance, in units of the robust scale (the
/// median distance of the points from their nodes, at least the points'
/// standard deviation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RobustLoss {
    /// Plain squares: every point counts fully.
    Squared,
    /// Squares up to `k` times the scale, linear beyond.
    Huber {
        /// Where the loss turns linear, in units of the scale.
        k: f64,
    },
    /// `log(1 + (d / k)^2)`: a point far off counts almost nothing.
    Cauchy {
        /// In units of the scale.
        k: f64,
    },
}

impl RobustLoss {
    /// The IRLS weight of a point `u` standard deviations off.
    fn weight(self, u: f64) -> f64 {
        match self {
            RobustLoss::Squared => 1.0,
            RobustLoss::Huber { k } if u > k => k / u,
            RobustLoss::Huber { .. } => 1.0,
            RobustLoss::Cauchy { k } => 1.0 / (1.0 + (u / k).powi(2)),
        }
    }
}

/// Settings of the prior fit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PriorOptions {
    /// Whether the prior is used at all (where the model has modes).
    pub enabled: bool,
    /// The expected distance of a 3D point from its node, as a fraction of
    /// the head's size (the RMS distance of the feature nodes from their
    /// centre): the prior's strength is its inverse. Default 0.008, about
    /// 0.7 mm on the shipped head: the measured error of triangulated points,
    /// and the best of a sweep from 0.003 to 0.024 (docs/accuracy.md).
    pub point_sd: f64,
    /// The loss on the points.
    pub loss: RobustLoss,
    /// Use at most this many modes (the first ones).
    pub max_modes: usize,
    /// Cap on reweighting rounds.
    pub max_rounds: usize,
    /// Place the one-view points again after the fit, at the depth of the
    /// fitted face's node on their ray, and fit once more.
    pub replace_one_view: bool,
}

impl Default for PriorOptions {
    fn default() -> Self {
        PriorOptions {
            enabled: true,
            point_sd: 0.008,
            loss: RobustLoss::Cauchy { k: 3.0 },
            max_modes: usize::MAX,
            max_rounds: 10,
            replace_one_view: false,
        }
    }
}

/// The result of the prior fit.
#[derive(Clone, Debug, PartialEq)]
pub struct PriorFit {
    /// The similarity pose.
    pub pose: Pose,
    /// The mode weights (standard deviations of the population).
    pub weights: Vec<f64>,
    /// `sqrt(sum w_k^2)`: how far the face is from the average one, in
    /// standard deviations (for a typical face about `sqrt(modes)`; the
    /// fit's shrinkage makes it smaller).
    pub mahalanobis: f64,
    /// The standard deviation of a point used, rig units.
    pub point_sd: f64,
    /// The distance that the robust loss measures points in, rig units:
    /// the median distance of the points from their nodes, or `point_sd`
    /// where that is larger.
    pub robust_scale: f64,
    /// Per point: its node on the fitted face, `n_i + B_i w`, model frame.
    pub nodes: Vec<Point3<f64>>,
    /// Per point: distance from its node after the fit, rig units.
    pub residuals: Vec<f64>,
    /// Per point: its own uncertainty as given (`PriorData::own_sd`).
    pub own_sd: Vec<f64>,
    /// Per point: how much the fit trusts it (1 = fully), the robust loss's
    /// weight times `sd^2 / (sd^2 + own_sd^2)`.
    pub robust_weights: Vec<f64>,
    /// Residual evaluations over all LM runs.
    pub evaluations: usize,
    /// Reweighting rounds.
    pub rounds: usize,
}

/// The nodes, their mode blocks and their targets.
#[derive(Clone, Copy, Debug)]
pub struct PriorData<'a> {
    /// Feature nodes, model frame.
    pub nodes: &'a [Point3<f64>],
    /// Per node `[xyz][mode]`: `3 * modes` numbers each.
    pub blocks: &'a [f64],
    /// Number of modes in `blocks`.
    pub modes: usize,
    /// Targets, rig frame.
    pub targets: &'a [Point3<f64>],
    /// Per target, an uncertainty of its own (rig units) added to the
    /// points' standard deviation in quadrature: for a triangulated point,
    /// how far it lies from its two rays (two marks that disagree); empty
    /// for none.
    pub own_sd: &'a [f64],
    /// Per target, whether the robust loss leaves it be (counts it fully
    /// however far off): a point the user placed to correct a detector's.
    /// Empty for none.
    pub trusted: &'a [bool],
}

impl PriorData<'_> {
    /// Target `i`'s standard deviation for a base `sd`.
    fn sd(&self, i: usize, sd: f64) -> f64 {
        let own = self.own_sd.get(i).copied().unwrap_or(0.0);
        (sd * sd + own * own).sqrt()
    }

    fn block(&self, i: usize, axis: usize) -> &[f64] {
        let m = self.modes;
        &self.blocks[(3 * i + axis) * m..(3 * i + axis + 1) * m]
    }

    /// `n_i + B_i w`.
    pub fn shaped(&self, i: usize, w: &[f64]) -> Point3<f64> {
        let dot = |a: usize| self.block(i, a).iter().zip(w).map(|(b, w)| b * w).sum();
        self.nodes[i] + Vector3::new(dot(0), dot(1), dot(2))
    }
}

/// Fits pose and weights from `start`; `sd` is the points' standard
/// deviation in rig units.
///
/// The cost is quadratic in the weights for a fixed pose, so the weights
/// are solved in closed form inside each evaluation (variable projection,
/// Golub & Pereyra 1973) and LM runs on the seven pose parameters with the
/// exact Jacobian of the projected residuals: the joint optimum at the cost
/// of a 7-parameter problem.
pub fn fit_prior(
    data: &PriorData<'_>,
    start: &Pose,
    sd: f64,
    options: &PriorOptions,
) -> Result<PriorFit, RigidError> {
    let n = data.nodes.len();
    let m = data.modes;
    if n < 3 || data.targets.len() != n || data.blocks.len() != 3 * m * n {
        return Err(RigidError::TooFewPoints(n));
    }
    let finite = |p: &Point3<f64>| p.coords.iter().all(|c| c.is_finite());
    if !(data.targets.iter().all(finite) && sd > 0.0 && sd.is_finite()) {
        return Err(RigidError::NonFinite);
    }
    let mut pose = *start;
    let mut rho = vec![1.0; n];
    let (mut rounds, mut evaluations) = (0, 0);
    let mut scale = sd;
    let w = loop {
        rounds += 1;
        let problem = Problem::new(data, &rho, sd, pose);
        let (problem, report) = LevenbergMarquardt::new()
            .with_patience(50)
            .with_ftol(1e-7)
            .with_xtol(1e-7)
            .minimize(problem);
        evaluations += report.number_of_evaluations;
        // Near the optimum (a later round starts there) LM may find no step
        // that lowers the cost: that is the optimum, as in `crate::rigid`.
        let at_optimum = matches!(
            report.termination,
            levenberg_marquardt::TerminationReason::NoImprovementPossible(_)
        );
        if !(report.termination.was_successful() || at_optimum) {
            return Err(RigidError::NotConverged(format!(
                "{:?}",
                report.termination
            )));
        }
        pose = Pose::from_params(&problem.params);
        let w = problem.weights(&pose);
        if matches!(options.loss, RobustLoss::Squared) {
            break w;
        }
        let d = distances(data, &pose, &w);
        scale = robust_scale(&d, sd);
        let new_rho: Vec<f64> = d
            .iter()
            .enumerate()
            .map(|(i, d)| match data.trusted.get(i) {
                Some(true) => 1.0,
                _ => options.loss.weight(d / data.sd(i, scale)),
            })
            .collect();
        let change = largest_change(&new_rho, &rho);
        // The last weights are those of the final distances (one reweighting
        // past the last solve, within 0.05 of the ones it used): what is
        // reported and what the parts scale by agree with the residuals.
        rho = new_rho;
        if change < 0.05 || rounds >= options.max_rounds.max(1) {
            break w;
        }
    };
    let residuals = distances(data, &pose, &w);
    Ok(PriorFit {
        nodes: (0..n).map(|i| data.shaped(i, &w)).collect(),
        pose,
        mahalanobis: w.iter().map(|x| x * x).sum::<f64>().sqrt(),
        weights: w,
        point_sd: sd,
        robust_scale: scale,
        residuals,
        own_sd: (0..n)
            .map(|i| data.own_sd.get(i).copied().unwrap_or(0.0))
            .collect(),
        robust_weights: (0..n)
            .map(|i| rho[i] * (sd / data.sd(i, sd)).powi(2))
            .collect(),
        evaluations,
        rounds,
    })
}

/// The scale of the robust loss: the median of the distances `d` (what a
/// typical point is off, model misfit included, so that only points far
/// beyond the others lose weight), at least `sd`.
fn robust_scale(d: &[f64], sd: f64) -> f64 {
    let mut s = d.to_vec();
    s.sort_by(f64::total_cmp);
    s.get(s.len() / 2).copied().unwrap_or(sd).max(sd)
}

/// The Mahalanobis norm below which 99.9 % of a population of `modes`
/// independent standard normal weights lies (the chi distribution's
/// quantile, by the Wilson-Hilferty approximation).
pub fn typical_max(modes: usize) -> f64 {
    let k = modes.max(1) as f64;
    let z = 3.090_232; // the normal's 99.9 % quantile
    let a = 2.0 / (9.0 * k);
    (k * (1.0 - a + z * a.sqrt()).powi(3)).sqrt()
}

/// A factored `I + s^2 G`, shared between the residuals and the Jacobian.
type Factored = Rc<Cholesky<f64, Dyn>>;

fn distances(data: &PriorData<'_>, pose: &Pose, w: &[f64]) -> Vec<f64> {
    (0..data.nodes.len())
        .map(|i| (pose.apply(&data.shaped(i, w)) - data.targets[i]).norm())
        .collect()
}

/// The projected problem for fixed robust weights. With `c_i =
/// sqrt(rho_i) / sd_i` the residuals are `F_i = c_i (s R (n_i + B_i w) + T -
/// t_i)` and `w` itself, and `w*(pose)` solves `(I + s^2 G) w = s sum_i
/// c_i^2 B_i^T (R^T (t_i - T) - s n_i)` with `G = sum_i c_i^2 B_i^T B_i`,
/// which does not depend on the pose.
struct Problem<'a> {
    data: &'a PriorData<'a>,
    /// `c_i`.
    c: Vec<f64>,
    /// Rows `c_i B_i`, `3n x m`, and its transpose.
    bc: DMatrix<f64>,
    bct: DMatrix<f64>,
    /// `G = bc^T bc`, `m x m`.
    g: DMatrix<f64>,
    params: OVector<f64, U7>,
    /// The last factored `I + s^2 G` and its `s`: LM asks for the Jacobian
    /// where it last evaluated the residuals.
    factored: RefCell<Option<(f64, Factored)>>,
}

impl<'a> Problem<'a> {
    fn new(data: &'a PriorData<'a>, rho: &[f64], sd: f64, pose: Pose) -> Problem<'a> {
        let (n, m) = (data.nodes.len(), data.modes);
        let c: Vec<f64> = rho
            .iter()
            .enumerate()
            .map(|(i, r)| r.sqrt() / data.sd(i, sd))
            .collect();
        let bc = DMatrix::from_fn(3 * n, m, |row, k| {
            data.block(row / 3, row % 3)[k] * c[row / 3]
        });
        let bct = bc.transpose();
        Problem {
            data,
            c,
            g: &bct * &bc,
            bc,
            bct,
            params: pose.to_params(),
            factored: RefCell::default(),
        }
    }

    /// `I + s^2 G`, factored.
    fn normal(&self, s: f64) -> Option<Factored> {
        if let Some((at, chol)) = &*self.factored.borrow()
            && *at == s
        {
            return Some(chol.clone());
        }
        let mut a = &self.g * (s * s);
        for k in 0..self.data.modes {
            a[(k, k)] += 1.0;
        }
        let chol = Rc::new(a.cholesky()?);
        *self.factored.borrow_mut() = Some((s, chol.clone()));
        Some(chol)
    }

    /// Stacks per-point 3-vectors times `c_i`, one column per function.
    fn stack<const K: usize>(&self, v: impl Fn(usize) -> [Vector3<f64>; K]) -> DMatrix<f64> {
        let n = self.data.nodes.len();
        let mut out = DMatrix::zeros(3 * n, K);
        for i in 0..n {
            for (col, vi) in v(i).iter().enumerate() {
                for a in 0..3 {
                    out[(3 * i + a, col)] = vi[a] * self.c[i];
                }
            }
        }
        out
    }

    /// `w*(pose)`.
    fn weights(&self, pose: &Pose) -> Vec<f64> {
        let Some(chol) = self.normal(pose.scale) else {
            return vec![0.0; self.data.modes];
        };
        let rt = pose.rotation().transpose();
        let s = pose.scale;
        let v =
            self.stack(|i| {
                [rt * (self.data.targets[i].coords - pose.translation)
                    - self.data.nodes[i].coords * s]
            });
        let rhs = &self.bct * v * s;
        chol.solve(&rhs).column(0).iter().copied().collect()
    }
}

impl LeastSquaresProblem<f64, Dyn, U7> for Problem<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, U7>;
    type ParameterStorage = Owned<f64, U7>;

    fn set_params(&mut self, x: &OVector<f64, U7>) {
        self.params.copy_from(x);
    }

    fn params(&self) -> OVector<f64, U7> {
        self.params
    }

    fn residuals(&self) -> Option<OVector<f64, Dyn>> {
        let pose = Pose::from_params(&self.params);
        let w = self.weights(&pose);
        let n = self.data.nodes.len();
        let mut out = OVector::<f64, Dyn>::zeros(3 * n + w.len());
        for i in 0..n {
            let d = (pose.apply(&self.data.shaped(i, &w)) - self.data.targets[i]) * self.c[i];
            out.fixed_rows_mut::<3>(3 * i).copy_from(&d);
        }
        out.rows_mut(3 * n, w.len()).copy_from_slice(&w);
        Some(out)
    }

    /// Hand-written, exact: `dr/dtheta_j = dF/dtheta_j + M dw/dtheta_j`,
    /// where `dF/dtheta_j` is the pose derivative at fixed weights (the
    /// columns of [`crate::rigid`] at the shaped node `p_i = n_i + B_i w`),
    /// `M = dF/dw` (`c_i s R B_i` over the identity), and, from the normal
    /// equations `M^T F = 0`, `dw/dtheta_j = -(M^T M)^-1 ((dM/dtheta_j)^T F
    /// + M^T dF/dtheta_j)`.
    fn jacobian(&self) -> Option<OMatrix<f64, Dyn, U7>> {
        let x = &self.params;
        let pose = Pose::from_params(x);
        let w = self.weights(&pose);
        let chol = self.normal(pose.scale)?;
        let (n, m) = (self.data.nodes.len(), w.len());
        let s = x[6];
        // d(s R)/d theta_j for the angles and the scale (zero for T).
        let d_sr = similarity_derivatives(x);
        let r = d_sr[3];
        let sr_t = (r * s).transpose();
        let shaped: Vec<Vector3<f64>> = (0..n).map(|i| self.data.shaped(i, &w).coords).collect();
        // dF_i/dtheta_j / c_i at fixed weights.
        let df = |i: usize| -> [Vector3<f64>; 7] {
            let p = shaped[i];
            [
                d_sr[0] * p,
                d_sr[1] * p,
                d_sr[2] * p,
                Vector3::x(),
                Vector3::y(),
                Vector3::z(),
                d_sr[3] * p,
            ]
        };
        let f: Vec<Vector3<f64>> = (0..n)
            .map(|i| r * shaped[i] * s + pose.translation - self.data.targets[i].coords)
            .collect();
        // Per point and column: (d sR / d theta_j)^T f_i + (sR)^T dF_i/dtheta_j;
        // times c_i here and c_i in bc^T make the c_i^2 of both terms.
        let v = self.stack(|i| {
            let d = df(i);
            let from_m = |k: usize| d_sr[k].transpose() * f[i];
            [
                from_m(0) + sr_t * d[0],
                from_m(1) + sr_t * d[1],
                from_m(2) + sr_t * d[2],
                sr_t * d[3],
                sr_t * d[4],
                sr_t * d[5],
                from_m(3) + sr_t * d[6],
            ]
        });
        let dw = -chol.solve(&(&self.bct * v));
        // c_i B_i dw, stacked.
        let bdw = &self.bc * &dw;
        let mut j = OMatrix::<f64, Dyn, U7>::zeros(3 * n + m);
        for i in 0..n {
            let d = df(i);
            for col in 0..7 {
                let bd = Vector3::new(
                    bdw[(3 * i, col)],
                    bdw[(3 * i + 1, col)],
                    bdw[(3 * i + 2, col)],
                );
                let total = d[col] * self.c[i] + r * bd * s;
                for a in 0..3 {
                    j[(3 * i + a, col)] = total[a];
                }
            }
        }
        j.rows_mut(3 * n, m).copy_from(&dw);
        Some(j)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic::Rng;
    use levenberg_marquardt::differentiate_numerically;

    /// Uniform in `[-1, 1)`.
    fn lcg(rng: &mut Rng) -> f64 {
        rng.range(-1.0, 1.0)
    }

    struct Case {
        nodes: Vec<Point3<f64>>,
        blocks: Vec<f64>,
        targets: Vec<Point3<f64>>,
        truth: (Pose, Vec<f64>),
    }

    fn case(seed: &mut Rng, n: usize, m: usize) -> Case {
        let nodes: Vec<_> = (0..n)
            .map(|_| Point3::new(8.0 * lcg(seed), 10.0 * lcg(seed), 6.0 * lcg(seed)))
            .collect();
        let blocks: Vec<f64> = (0..3 * n * m).map(|_| 0.3 * lcg(seed)).collect();
        let pose = Pose {
            omega: 0.3 * lcg(seed),
            phi: 0.3 * lcg(seed),
            kappa: 0.3 * lcg(seed),
            translation: Vector3::new(100.0, 5.0 * lcg(seed), 100.0),
            scale: 1.0 + 0.2 * lcg(seed),
        };
        let w: Vec<f64> = (0..m).map(|_| 1.5 * lcg(seed)).collect();
        let data = PriorData {
            nodes: &nodes,
            blocks: &blocks,
            modes: m,
            targets: &[],
            own_sd: &[],
            trusted: &[],
        };
        let targets = (0..n).map(|i| pose.apply(&data.shaped(i, &w))).collect();
        Case {
            nodes,
            blocks,
            targets,
            truth: (pose, w),
        }
    }

    impl Case {
        fn data(&self) -> PriorData<'_> {
            PriorData {
                nodes: &self.nodes,
                blocks: &self.blocks,
                modes: self.truth.1.len(),
                targets: &self.targets,
                own_sd: &[],
                trusted: &[],
            }
        }
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let mut seed = Rng::new(5);
        let c = case(&mut seed, 9, 4);
        let data = c.data();
        let rho: Vec<f64> = (0..9).map(|i| 0.5 + 0.1 * i as f64).collect();
        let pose = Pose {
            omega: 0.2,
            phi: -0.4,
            kappa: 0.6,
            translation: Vector3::new(91.0, 2.0, 103.0),
            scale: 1.2,
        };
        let mut problem = Problem::new(&data, &rho, 0.3, pose);
        let numeric = differentiate_numerically(&mut problem).unwrap();
        let analytic = problem.jacobian().unwrap();
        let diff = (numeric - &analytic).norm();
        assert!(diff < 1e-6 * analytic.norm(), "{diff}");
    }

    #[test]
    fn the_projected_weights_are_the_joint_optimum() {
        // At w*(pose) the gradient of the full cost in the weights vanishes.
        let mut seed = Rng::new(8);
        let c = case(&mut seed, 12, 5);
        let data = c.data();
        let rho = vec![1.0; 12];
        let sd = 0.2;
        let problem = Problem::new(&data, &rho, sd, c.truth.0);
        let pose = Pose {
            scale: 1.1,
            ..c.truth.0
        };
        let w = problem.weights(&pose);
        let cost = |w: &[f64]| {
            distances(&data, &pose, w)
                .iter()
                .map(|d| (d / sd).powi(2))
                .sum::<f64>()
                + w.iter().map(|x| x * x).sum::<f64>()
        };
        for k in 0..5 {
            let mut up = w.clone();
            up[k] += 1e-5;
            let mut down = w.clone();
            down[k] -= 1e-5;
            let g = (cost(&up) - cost(&down)) / 2e-5;
            assert!(g.abs() < 1e-4 * cost(&w).max(1.0), "{k}: {g}");
        }
    }

    #[test]
    fn a_weak_prior_recovers_pose_and_weights() {
        let mut seed = Rng::new(9);
        for _ in 0..10 {
            let c = case(&mut seed, 15, 5);
            let start = Pose {
                translation: Vector3::new(90.0, 0.0, 110.0),
                ..Pose::IDENTITY
            };
            let options = PriorOptions {
                loss: RobustLoss::Squared,
                ..Default::default()
            };
            let fit = fit_prior(&c.data(), &start, 1e-6, &options).unwrap();
            let (pose, w) = &c.truth;
            assert!((fit.pose.rotation() - pose.rotation()).norm() < 1e-6);
            assert!((fit.pose.scale - pose.scale).abs() < 1e-6);
            for (a, b) in fit.weights.iter().zip(w) {
                assert!((a - b).abs() < 1e-5, "{a} vs {b}");
            }
            assert!(fit.residuals.iter().all(|r| *r < 1e-5));
        }
    }

    #[test]
    fn a_strong_prior_keeps_the_average_shape() {
        let mut seed = Rng::new(2);
        let c = case(&mut seed, 15, 5);
        let fit = fit_prior(&c.data(), &Pose::IDENTITY, 1e6, &Default::default()).unwrap();
        assert!(fit.mahalanobis < 1e-6, "{}", fit.mahalanobis);
    }

    #[test]
    fn the_robust_loss_flags_a_far_point() {
        let mut seed = Rng::new(4);
        let mut c = case(&mut seed, 20, 3);
        c.targets[7].x += 5.0;
        let fit = fit_prior(&c.data(), &Pose::IDENTITY, 0.05, &Default::default()).unwrap();
        assert!(fit.robust_weights[7] < 0.01, "{:?}", fit.robust_weights);
        let others = fit
            .robust_weights
            .iter()
            .enumerate()
            .filter(|(i, _)| *i != 7);
        assert!(
            others.clone().all(|(_, r)| *r > 0.9),
            "{:?}",
            fit.robust_weights
        );
        for (a, b) in fit.weights.iter().zip(&c.truth.1) {
            assert!((a - b).abs() < 0.05, "{a} vs {b}");
        }
    }
}
