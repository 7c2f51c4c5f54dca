//! Rigid adaptation: the rotation, translation and scale that bring the
//! model's feature nodes onto the triangulated 3D points.
//!
//! The paper minimises eq. (4), `sum_i |q_i - (R p_i + T)|^2`, over the Euler
//! angles of eq. (3) and the translation of eq. (2) with Levenberg-Marquardt;
//! since the text aligns *and scales* the model, a seventh parameter, one
//! uniform scale `s`, makes the transform `p' = s R p + T`. The solver starts
//! from the closed-form similarity (Horn / Umeyama), the global optimum of
//! the plain squared cost, so that no starting pose can trap it; LM then
//! handles per-point weights and the Huber loss (by iteratively reweighted
//! least squares), which the closed form cannot.
use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt, TerminationReason};
use nalgebra::{Dyn, Matrix3, OMatrix, OVector, Point3, U1, U7, VecStorage, Vector3};

/// A similarity transform `point_in_rig = scale * R * point_in_model + translation`.
///
/// `R = R(kappa) R(phi) R(omega)` with the three matrices of the paper's
/// eq. (3) (rotations about the x, y and z axes, in radians, in that order
/// applied to the point first: omega, then phi, then kappa).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// Rotation about the x axis, radians.
    pub omega: f64,
    /// Rotation about the y axis, radians.
    pub phi: f64,
    /// Rotation about the z axis, radians.
    pub kappa: f64,
    /// Translation `T` of eq. (2), in rig units.
    pub translation: Vector3<f64>,
    /// Uniform scale (rig units per model unit).
    pub scale: f64,
}

impl Pose {
    /// The identity transform.
    pub const IDENTITY: Pose = Pose {
        omega: 0.0,
        phi: 0.0,
        kappa: 0.0,
        translation: Vector3::new(0.0, 0.0, 0.0),
        scale: 1.0,
    };

    /// `R` of eq. (3).
    pub fn rotation(&self) -> Matrix3<f64> {
        euler_rotation(self.omega, self.phi, self.kappa)
    }

    /// Maps a model point to the rig frame.
    pub fn apply(&self, point_in_model: &Point3<f64>) -> Point3<f64> {
        Point3::from(self.rotation() * point_in_model.coords * self.scale + self.translation)
    }

    /// Maps a rig point back to the model frame.
    pub fn inverse_apply(&self, point_in_rig: &Point3<f64>) -> Point3<f64> {
        Point3::from(
            self.rotation().transpose() * (point_in_rig.coords - self.translation) / self.scale,
        )
    }

    /// The pose of a similarity given as a rotation matrix, a scale and a
    /// translation. The angles are recovered with `phi` in `[-pi/2, pi/2]`.
    pub fn from_similarity(rotation: &Matrix3<f64>, scale: f64, translation: Vector3<f64>) -> Pose {
        let (omega, phi, kappa) = euler_angles(rotation);
        Pose {
            omega,
            phi,
            kappa,
            translation,
            scale,
        }
    }

    pub(crate) fn to_params(self) -> OVector<f64, U7> {
        OVector::<f64, U7>::from_column_slice(&[
            self.omega,
            self.phi,
            self.kappa,
            self.translation.x,
            self.translation.y,
            self.translation.z,
            self.scale,
        ])
    }

    pub(crate) fn from_params(x: &OVector<f64, U7>) -> Pose {
        Pose {
            omega: x[0],
            phi: x[1],
            kappa: x[2],
            translation: Vector3::new(x[3], x[4], x[5]),
            scale: x[6],
        }
    }
}

fn rot_omega(w: f64) -> Matrix3<f64> {
    let (s, c) = w.sin_cos();
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, s, 0.0, -s, c)
}
fn rot_phi(p: f64) -> Matrix3<f64> {
    let (s, c) = p.sin_cos();
    Matrix3::new(c, 0.0, -s, 0.0, 1.0, 0.0, s, 0.0, c)
}
fn rot_kappa(k: f64) -> Matrix3<f64> {
    let (s, c) = k.sin_cos();
    Matrix3::new(c, s, 0.0, -s, c, 0.0, 0.0, 0.0, 1.0)
}
fn d_rot_omega(w: f64) -> Matrix3<f64> {
    let (s, c) = w.sin_cos();
    Matrix3::new(0.0, 0.0, 0.0, 0.0, -s, c, 0.0, -c, -s)
}
fn d_rot_phi(p: f64) -> Matrix3<f64> {
    let (s, c) = p.sin_cos();
    Matrix3::new(-s, 0.0, -c, 0.0, 0.0, 0.0, c, 0.0, -s)
}
fn d_rot_kappa(k: f64) -> Matrix3<f64> {
    let (s, c) = k.sin_cos();
    Matrix3::new(-s, c, 0.0, -c, -s, 0.0, 0.0, 0.0, 0.0)
}

/// `R(kappa) R(phi) R(omega)`, eq. (3).
pub fn euler_rotation(omega: f64, phi: f64, kappa: f64) -> Matrix3<f64> {
    rot_kappa(kappa) * rot_phi(phi) * rot_omega(omega)
}

/// Inverse of [`euler_rotation`]: `(omega, phi, kappa)`.
/// From eq. (3): `R[2,0] = sin phi`, `R[2,1] = -cos phi sin omega`,
/// `R[2,2] = cos phi cos omega`, `R[1,0] = -sin kappa cos phi`,
/// `R[0,0] = cos kappa cos phi`.
pub fn euler_angles(r: &Matrix3<f64>) -> (f64, f64, f64) {
    let phi = r[(2, 0)].clamp(-1.0, 1.0).asin();
    if phi.cos() > 1e-9 {
        (
            f64::atan2(-r[(2, 1)], r[(2, 2)]),
            phi,
            f64::atan2(-r[(1, 0)], r[(0, 0)]),
        )
    } else {
        // Gimbal lock: only omega +- kappa is defined; put it all in omega.
        (f64::atan2(r[(0, 1)], r[(1, 1)]), phi, 0.0)
    }
}

/// The loss applied to each point's 3D distance.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum Loss {
    /// Plain squares, the paper's eq. (4).
    #[default]
    Squared,
    /// Huber: squares up to `delta` (rig units), linear beyond, so that one
    /// misplaced point cannot tilt the head.
    Huber {
        /// Distance at which the loss turns linear.
        delta: f64,
    },
}

/// Settings of the rigid solve.
#[derive(Clone, Debug, PartialEq)]
pub struct RigidOptions {
    /// Loss on each point's distance.
    pub loss: Loss,
    /// Start pose; `None` starts from the closed-form similarity.
    pub initial: Option<Pose>,
    /// Cap on residual evaluations of one LM run, per parameter plus one.
    pub patience: usize,
    /// Cap on reweighting rounds of the Huber loss.
    pub max_reweights: usize,
}

impl Default for RigidOptions {
    fn default() -> Self {
        RigidOptions {
            loss: Loss::Squared,
            initial: None,
            patience: 100,
            max_reweights: 30,
        }
    }
}

/// Why LM stopped (mirrors `levenberg_marquardt::TerminationReason`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Termination {
    /// The ftol or xtol test passed.
    Converged,
    /// The residuals are exactly zero.
    ResidualsZero,
    /// The gradient vanished (gtol).
    Orthogonal,
    /// The point is optimal to machine precision: no step can lower the cost.
    MachinePrecision,
}

/// The result of a rigid fit.
#[derive(Clone, Debug, PartialEq)]
pub struct RigidFit {
    /// The fitted similarity.
    pub pose: Pose,
    /// Root mean square of the 3D distances, rig units (unweighted).
    pub rms: f64,
    /// 3D distance of each point from its transformed node, rig units.
    pub residuals: Vec<f64>,
    /// Final weight of each point (user weight times robust weight).
    pub weights: Vec<f64>,
    /// Residual evaluations over all LM runs.
    pub evaluations: usize,
    /// Reweighting rounds (1 for the squared loss).
    pub rounds: usize,
    /// Why the last LM run stopped.
    pub termination: Termination,
}

/// Why a rigid fit failed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum RigidError {
    /// Fewer than three points, or the lengths of the inputs differ.
    #[error("the rigid fit needs at least three points with a node each (got {0})")]
    TooFewPoints(usize),
    /// All points on one line (or one point): the rotation is undetermined.
    #[error("the points are collinear, so the head's rotation is undetermined")]
    Degenerate,
    /// A coordinate or weight is NaN, infinite or negative.
    #[error("a point, node or weight is not a finite number (or a weight is negative)")]
    NonFinite,
    /// LM stopped without success.
    #[error("Levenberg-Marquardt did not converge: {0}")]
    NotConverged(String),
}

/// How far from a line the points of a rigid fit must lie: their
/// [`breadth`] (a face's marks: about 0.7). Below it the rotation about
/// the line is a guess.
pub const MIN_BREADTH: f64 = 0.02;

/// How far `points` are from lying on a line: the ratio of their spread
/// across their main direction to their spread along it (the root of the
/// ratio of the second to the first principal variance; 0 for points on a
/// line or in one place).
pub fn breadth(points: &[Point3<f64>]) -> f64 {
    if points.is_empty() {
        return 0.0;
    }
    let mean = points.iter().map(|p| p.coords).sum::<Vector3<f64>>() / points.len() as f64;
    let cov = points
        .iter()
        .map(|p| (p.coords - mean) * (p.coords - mean).transpose())
        .sum::<Matrix3<f64>>();
    let mut e: Vec<f64> = cov.symmetric_eigenvalues().iter().copied().collect();
    e.sort_by(|a, b| b.total_cmp(a));
    if e[0] > 0.0 {
        (e[1].max(0.0) / e[0]).sqrt()
    } else {
        0.0
    }
}

/// Fits `target ~ s R node + T`, optionally weighted (`weights` empty for all 1).
pub fn fit_rigid(
    nodes_in_model: &[Point3<f64>],
    targets_in_rig: &[Point3<f64>],
    weights: &[f64],
    options: &RigidOptions,
) -> Result<RigidFit, RigidError> {
    let n = nodes_in_model.len();
    if n != targets_in_rig.len() || (!weights.is_empty() && weights.len() != n) || n < 3 {
        return Err(RigidError::TooFewPoints(n.min(targets_in_rig.len())));
    }
    let finite = |p: &Point3<f64>| p.coords.iter().all(|c| c.is_finite());
    if !nodes_in_model.iter().chain(targets_in_rig).all(finite)
        || !weights.iter().all(|w| w.is_finite() && *w >= 0.0)
    {
        return Err(RigidError::NonFinite);
    }
    if breadth(targets_in_rig) < MIN_BREADTH || breadth(nodes_in_model) < MIN_BREADTH {
        return Err(RigidError::Degenerate);
    }
    let user_weights: Vec<f64> = if weights.is_empty() {
        vec![1.0; n]
    } else {
        weights.to_vec()
    };
    let mut pose = match options.initial {
        Some(p) => p,
        None => {
            let (r, s, t) = similarity_closed_form(nodes_in_model, targets_in_rig, &user_weights)?;
            Pose::from_similarity(&r, s, t)
        }
    };
    let mut w = user_weights.clone();
    let (mut evaluations, mut rounds) = (0, 0);
    let mut termination;
    loop {
        rounds += 1;
        let problem = Problem {
            nodes: nodes_in_model,
            targets: targets_in_rig,
            sqrt_w: w.iter().map(|w| w.sqrt()).collect(),
            params: pose.to_params(),
        };
        let (problem, report) = LevenbergMarquardt::new()
            .with_ftol(0.0)
            .with_patience(options.patience.max(1))
            .minimize(problem);
        evaluations += report.number_of_evaluations;
        termination = match report.termination {
            TerminationReason::Converged { .. } => Termination::Converged,
            TerminationReason::ResidualsZero => Termination::ResidualsZero,
            TerminationReason::Orthogonal => Termination::Orthogonal,
            TerminationReason::NoImprovementPossible(_) => Termination::MachinePrecision,
            other => return Err(RigidError::NotConverged(format!("{other:?}"))),
        };
        pose = Pose::from_params(&gauss_newton_polish(problem));
        let Loss::Huber { delta } = options.loss else {
            break;
        };
        let dist = distances(&pose, nodes_in_model, targets_in_rig);
        let new_w: Vec<f64> = dist
            .iter()
            .zip(&user_weights)
            .map(|(d, u)| u * if *d <= delta { 1.0 } else { delta / d })
            .collect();
        let change = largest_change(&new_w, &w);
        w = new_w;
        if change < 1e-9 || rounds >= options.max_reweights {
            break;
        }
    }
    let residuals = distances(&pose, nodes_in_model, targets_in_rig);
    let rms = (residuals.iter().map(|d| d * d).sum::<f64>() / n as f64).sqrt();
    Ok(RigidFit {
        pose,
        rms,
        residuals,
        weights: w,
        evaluations,
        rounds,
        termination,
    })
}

/// Two Gauss-Newton steps from LM's answer. LM judges progress by the cost,
/// which near the optimum changes by less than its own rounding error well
/// before the parameters stop moving (a rotation error of 1e-9 changes the
/// cost by ~1e-18 of itself); the normal equations still see the gradient,
/// so these steps bring the pose to the optimum's full precision. A step is
/// kept only if the cost does not grow beyond rounding.
fn gauss_newton_polish(mut problem: Problem<'_>) -> OVector<f64, U7> {
    for _ in 0..2 {
        let (Some(r), Some(j)) = (problem.residuals(), problem.jacobian()) else {
            break;
        };
        let Some(chol) = (j.transpose() * &j).cholesky() else {
            break;
        };
        let step = chol.solve(&(-(j.transpose() * &r)));
        let before = problem.params;
        problem.set_params(&(before + step));
        match problem.residuals() {
            Some(r2) if r2.norm_squared() <= r.norm_squared() * (1.0 + 1e-12) => {}
            _ => {
                problem.set_params(&before);
                break;
            }
        }
    }
    problem.params
}

/// The derivatives of `s R` (eq. 3 times the scale) with respect to omega,
/// phi, kappa and `s`, at the pose parameters `x`; the last is `R` itself.
pub(crate) fn similarity_derivatives(x: &OVector<f64, U7>) -> [Matrix3<f64>; 4] {
    let (rw, rp, rk) = (rot_omega(x[0]), rot_phi(x[1]), rot_kappa(x[2]));
    let s = x[6];
    [
        rk * rp * d_rot_omega(x[0]) * s,
        rk * d_rot_phi(x[1]) * rw * s,
        d_rot_kappa(x[2]) * rp * rw * s,
        rk * rp * rw,
    ]
}

/// The largest difference between two weight vectors (IRLS stops on it).
pub(crate) fn largest_change(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max)
}

fn distances(pose: &Pose, nodes: &[Point3<f64>], targets: &[Point3<f64>]) -> Vec<f64> {
    nodes
        .iter()
        .zip(targets)
        .map(|(p, q)| (pose.apply(p) - q).norm())
        .collect()
}

/// The weighted least-squares similarity `(R, s, T)` minimising
/// `sum_i w_i |q_i - (s R p_i + T)|^2` in closed form (Umeyama 1991, with
/// Horn's reflection guard).
pub fn similarity_closed_form(
    p: &[Point3<f64>],
    q: &[Point3<f64>],
    w: &[f64],
) -> Result<(Matrix3<f64>, f64, Vector3<f64>), RigidError> {
    let (r, s, t) = weighted_procrustes(p, q, w, true)?;
    Ok((r, s, t))
}

/// Weighted Procrustes: rotation (Kabsch), optionally the scale, and the
/// translation mapping `p` onto `q`.
pub(crate) fn weighted_procrustes(
    p: &[Point3<f64>],
    q: &[Point3<f64>],
    w: &[f64],
    with_scale: bool,
) -> Result<(Matrix3<f64>, f64, Vector3<f64>), RigidError> {
    let total: f64 = w.iter().sum();
    if p.len() < 2 || !(total > 0.0) {
        return Err(RigidError::TooFewPoints(p.len()));
    }
    let mean = |x: &[Point3<f64>]| {
        x.iter()
            .zip(w)
            .map(|(a, w)| a.coords * *w)
            .sum::<Vector3<f64>>()
            / total
    };
    let (mp, mq) = (mean(p), mean(q));
    let mut cov = Matrix3::zeros();
    let mut var_p = 0.0;
    for ((a, b), w) in p.iter().zip(q).zip(w) {
        let (da, db) = (a.coords - mp, b.coords - mq);
        cov += db * da.transpose() * *w;
        var_p += da.norm_squared() * *w;
    }
    let svd = cov.svd(true, true);
    let (Some(u), Some(vt)) = (svd.u, svd.v_t) else {
        return Err(RigidError::Degenerate);
    };
    let sv = svd.singular_values;
    let mut sorted = [sv[0], sv[1], sv[2]];
    sorted.sort_by(|a, b| b.total_cmp(a));
    if !(sorted[0] > 0.0) || sorted[1] <= sorted[0] * 1e-10 {
        return Err(RigidError::Degenerate);
    }
    let d = (u * vt).determinant().signum();
    // Put the sign on the smallest singular value.
    let smallest = (0..3).min_by(|&a, &b| sv[a].total_cmp(&sv[b])).unwrap_or(2);
    let mut flip = Matrix3::identity();
    flip[(smallest, smallest)] = d;
    let r = u * flip * vt;
    let s = if with_scale {
        (0..3).map(|i| sv[i] * flip[(i, i)]).sum::<f64>() / var_p
    } else {
        1.0
    };
    let t = mq - r * mp * s;
    Ok((r, s, t))
}

struct Problem<'a> {
    nodes: &'a [Point3<f64>],
    targets: &'a [Point3<f64>],
    sqrt_w: Vec<f64>,
    params: OVector<f64, U7>,
}

impl LeastSquaresProblem<f64, Dyn, U7> for Problem<'_> {
    type ResidualStorage = VecStorage<f64, Dyn, U1>;
    type JacobianStorage = VecStorage<f64, Dyn, U7>;
    type ParameterStorage = nalgebra::ArrayStorage<f64, 7, 1>;

    fn set_params(&mut self, x: &OVector<f64, U7>) {
        self.params.copy_from(x);
    }

    fn params(&self) -> OVector<f64, U7> {
        self.params
    }

    fn residuals(&self) -> Option<OVector<f64, Dyn>> {
        let pose = Pose::from_params(&self.params);
        let r = pose.rotation() * pose.scale;
        let mut out = OVector::<f64, Dyn>::zeros(3 * self.nodes.len());
        for (i, (p, q)) in self.nodes.iter().zip(self.targets).enumerate() {
            let d = (r * p.coords + pose.translation - q.coords) * self.sqrt_w[i];
            out.fixed_rows_mut::<3>(3 * i).copy_from(&d);
        }
        Some(out)
    }

    /// Hand-written: `d(s R p + T)` with respect to omega, phi, kappa (through
    /// the derivatives of the three factors of eq. 3), T and s.
    fn jacobian(&self) -> Option<OMatrix<f64, Dyn, U7>> {
        let [dw, dp, dk, r] = similarity_derivatives(&self.params);
        let mut j = OMatrix::<f64, Dyn, U7>::zeros(3 * self.nodes.len());
        for (i, p) in self.nodes.iter().enumerate() {
            let sw = self.sqrt_w[i];
            let cols = [dw * p.coords, dp * p.coords, dk * p.coords];
            for a in 0..3 {
                for (c, col) in cols.iter().enumerate() {
                    j[(3 * i + a, c)] = col[a] * sw;
                }
                j[(3 * i + a, 3 + a)] = sw;
            }
            let rpv = r * p.coords;
            for a in 0..3 {
                j[(3 * i + a, 6)] = rpv[a] * sw;
            }
        }
        Some(j)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use levenberg_marquardt::differentiate_numerically;

    /// A deterministic pseudo-random stream for tests.
    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*seed >> 11) as f64) / ((1u64 << 53) as f64) * 2.0 - 1.0
    }

    fn cloud(seed: &mut u64, n: usize) -> Vec<Point3<f64>> {
        (0..n)
            .map(|_| Point3::new(8.0 * lcg(seed), 10.0 * lcg(seed), 6.0 * lcg(seed)))
            .collect()
    }

    #[test]
    fn euler_angles_round_trip() {
        let mut seed = 7;
        for _ in 0..100 {
            let (w, p, k) = (
                3.0 * lcg(&mut seed),
                1.5 * lcg(&mut seed),
                3.0 * lcg(&mut seed),
            );
            let r = euler_rotation(w, p, k);
            assert!((r * r.transpose() - Matrix3::identity()).norm() < 1e-12);
            assert!((r.determinant() - 1.0).abs() < 1e-12);
            let (w2, p2, k2) = euler_angles(&r);
            assert!((euler_rotation(w2, p2, k2) - r).norm() < 1e-12);
        }
    }

    #[test]
    fn eq3_factor_order_is_kappa_phi_omega() {
        // A pure omega rotation turns y towards -z (eq. 3's sign convention).
        let r = euler_rotation(0.3, 0.0, 0.0);
        let v = r * Vector3::y();
        assert!((v - Vector3::new(0.0, 0.3f64.cos(), -(0.3f64.sin()))).norm() < 1e-15);
        let full = euler_rotation(0.1, 0.2, 0.3);
        assert!((full - rot_kappa(0.3) * rot_phi(0.2) * rot_omega(0.1)).norm() < 1e-15);
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let mut seed = 3;
        let nodes = cloud(&mut seed, 12);
        let targets = cloud(&mut seed, 12);
        let mut problem = Problem {
            nodes: &nodes,
            targets: &targets,
            sqrt_w: (0..12).map(|i| 0.5 + i as f64 * 0.1).collect(),
            params: OVector::<f64, U7>::from_column_slice(&[0.3, -0.2, 0.5, 1.0, -2.0, 3.0, 1.3]),
        };
        let numeric = differentiate_numerically(&mut problem).unwrap();
        let analytic = problem.jacobian().unwrap();
        let diff = (numeric - &analytic).norm();
        assert!(diff < 1e-6 * analytic.norm(), "{diff}");
    }

    fn random_pose(seed: &mut u64) -> Pose {
        Pose {
            omega: 3.0 * lcg(seed),
            phi: 1.4 * lcg(seed),
            kappa: 3.0 * lcg(seed),
            translation: Vector3::new(100.0 * lcg(seed), 10.0 * lcg(seed), 100.0 * lcg(seed)),
            scale: 1.0 + 0.3 * lcg(seed),
        }
    }

    #[test]
    fn recovers_an_exact_pose() {
        let mut seed = 11;
        for _ in 0..50 {
            let nodes = cloud(&mut seed, 20);
            let truth = random_pose(&mut seed);
            let targets: Vec<_> = nodes.iter().map(|p| truth.apply(p)).collect();
            let fit = fit_rigid(&nodes, &targets, &[], &RigidOptions::default()).unwrap();
            assert!((fit.pose.rotation() - truth.rotation()).norm() < 1e-9);
            assert!((fit.pose.translation - truth.translation).norm() < 1e-8);
            assert!((fit.pose.scale - truth.scale).abs() < 1e-10);
            assert!(fit.rms < 1e-8);
        }
    }

    #[test]
    fn lm_matches_the_closed_form_on_noisy_data() {
        let mut seed = 5;
        for _ in 0..30 {
            let nodes = cloud(&mut seed, 25);
            let truth = random_pose(&mut seed);
            let targets: Vec<_> = nodes
                .iter()
                .map(|p| {
                    truth.apply(p)
                        + Vector3::new(lcg(&mut seed), lcg(&mut seed), lcg(&mut seed)) * 0.4
                })
                .collect();
            let (r, s, t) = similarity_closed_form(&nodes, &targets, &[1.0; 25]).unwrap();
            // Start LM far from the optimum; it must land on the closed form.
            let near = Pose::from_similarity(
                &(r * euler_rotation(0.2, -0.3, 0.25)),
                s * 1.2,
                t + Vector3::new(5.0, -3.0, 2.0),
            );
            for initial in [None, Some(near)] {
                let fit = fit_rigid(
                    &nodes,
                    &targets,
                    &[],
                    &RigidOptions {
                        initial,
                        ..Default::default()
                    },
                )
                .unwrap();
                assert!(
                    (fit.pose.rotation() - r).norm() < 1e-9,
                    "{:?} {} {} {} {}",
                    fit.termination,
                    (fit.pose.rotation() - r).norm(),
                    fit.pose.scale - s,
                    fit.rms,
                    fit.evaluations
                );
                assert!((fit.pose.scale - s).abs() < 1e-9);
                assert!((fit.pose.translation - t).norm() < 1e-9);
            }
        }
    }

    #[test]
    fn any_start_rotation_lands_on_the_same_optimum() {
        let mut seed = 17;
        let nodes = cloud(&mut seed, 20);
        let truth = random_pose(&mut seed);
        let targets: Vec<_> = nodes
            .iter()
            .map(|p| {
                truth.apply(p) + Vector3::new(lcg(&mut seed), lcg(&mut seed), lcg(&mut seed)) * 0.3
            })
            .collect();
        let reference = fit_rigid(&nodes, &targets, &[], &RigidOptions::default()).unwrap();
        // The data arrive in any orientation: rotate the targets, the fit follows exactly.
        for _ in 0..100 {
            let spin = random_pose(&mut seed);
            let rotated: Vec<_> = targets.iter().map(|q| spin.apply(q)).collect();
            let fit = fit_rigid(&nodes, &rotated, &[], &RigidOptions::default()).unwrap();
            let expected = spin.rotation() * reference.pose.rotation();
            assert!((fit.pose.rotation() - expected).norm() < 1e-9);
            assert!((fit.rms / spin.scale - reference.rms).abs() < 1e-9);
        }
    }

    #[test]
    fn huber_resists_an_outlier() {
        let mut seed = 23;
        let nodes = cloud(&mut seed, 20);
        let truth = random_pose(&mut seed);
        let mut targets: Vec<_> = nodes
            .iter()
            .map(|p| {
                truth.apply(p) + Vector3::new(lcg(&mut seed), lcg(&mut seed), lcg(&mut seed)) * 0.05
            })
            .collect();
        targets[4] += Vector3::new(15.0, -10.0, 8.0);
        let plain = fit_rigid(&nodes, &targets, &[], &RigidOptions::default()).unwrap();
        let robust = fit_rigid(
            &nodes,
            &targets,
            &[],
            &RigidOptions {
                loss: Loss::Huber { delta: 0.3 },
                ..Default::default()
            },
        )
        .unwrap();
        let err = |p: &Pose| {
            nodes
                .iter()
                .enumerate()
                .filter(|(i, _)| *i != 4)
                .map(|(_, n)| (p.apply(n) - truth.apply(n)).norm())
                .fold(0.0, f64::max)
        };
        assert!(
            err(&plain.pose) > 1.0,
            "the outlier tilts the plain fit: {}",
            err(&plain.pose)
        );
        assert!(
            err(&robust.pose) < 0.25,
            "Huber keeps the rest in place: {}",
            err(&robust.pose)
        );
        assert!(robust.weights[4] < 0.05 && robust.rounds > 1);
        // A zero weight removes the point altogether.
        let mut w = vec![1.0; 20];
        w[4] = 0.0;
        let weighted = fit_rigid(&nodes, &targets, &w, &RigidOptions::default()).unwrap();
        assert!(err(&weighted.pose) < 0.2);
    }

    #[test]
    fn bad_input_is_an_error() {
        let p = vec![Point3::origin(); 2];
        assert_eq!(
            fit_rigid(&p, &p, &[], &RigidOptions::default()),
            Err(RigidError::TooFewPoints(2))
        );
        let line: Vec<_> = (0..5).map(|i| Point3::new(i as f64, 0.0, 0.0)).collect();
        assert_eq!(
            fit_rigid(&line, &line, &[], &RigidOptions::default()),
            Err(RigidError::Degenerate)
        );
        let mut nan = line.clone();
        nan[1].y = f64::NAN;
        assert_eq!(
            fit_rigid(&line, &nan, &[], &RigidOptions::default()),
            Err(RigidError::NonFinite)
        );
    }
}
