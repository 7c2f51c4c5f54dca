//! Non-rigid adaptation of one face part: the paper's four steps (§2.3).
//!
//! 1. **Centring.** The part's feature nodes `p_i` and their required
//!    positions `q_i` are each moved so that their centroid (`c_p`, `c_q`)
//!    is at the origin.
//! 2. **Alignment.** A rotation `R` about the origin: either the paper's
//!    line-gradient criterion, eq. (5)-(7), or the least-squares (Kabsch)
//!    rotation of the centred nodes onto the centred targets.
//! 3. **Stretching.** Per-axis scales `S = diag(s_x, s_y, s_z)` by the least
//!    squares of eq. (8)-(9): `s_a = sum_i x_ia x'_ia / sum_i x_ia^2` over the
//!    rotated nodes `x_i` and centred targets `x'_i`.
//! 4. **Translation.** The text says the part is "translated back towards its
//!    original position by adding the position vector of the face part
//!    center calculated and subtracted in step 1"; two centres were
//!    subtracted there. We read it as the *required* centre `c_q`: the part
//!    ends at `x -> c_q + S R (x - c_p)`. Of all translations after step 3
//!    this is the one that minimises the node distances (the centred
//!    residuals sum to zero), while returning to `c_p` would undo the fit;
//!    `step_four_returns_to_the_target_centre` checks both claims.
//!
//! The paper's axes are those of its frontal camera, with the head facing
//! it; we work in the model's own frame (the targets mapped back through the
//! rigid pose), which is the same for a frontal head and stays meaningful for
//! a turned one.
use nalgebra::{Matrix3, Point3, Rotation3, Vector3};

use crate::border::Affine;

/// How step 2 finds the part's rotation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum RotationRule {
    /// Least-squares rotation of the centred nodes (Kabsch). The default:
    /// within 0.05 mm of eq. (5)-(7) on faces, and never ill-posed.
    #[default]
    LeastSquares,
    /// The paper's eq. (5)-(7): align the gradients `dy/dx`, `dz/dx` of the
    /// lines through three node pairs.
    LineGradient,
    /// No rotation (centring, stretching and translation only).
    None,
}

/// Settings of the per-part fit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PartOptions {
    /// Rule for step 2.
    pub rotation: RotationRule,
    /// Largest rotation a part may make, radians; larger ones are scaled
    /// back to it and reported (eq. 5-7 can swing a flat part such as the
    /// mouth by 30 degrees on noisy points).
    pub max_rotation_rad: f64,
    /// Whether step 3 runs (otherwise `S = I`).
    pub stretch: bool,
    /// Scales are clamped to `[1 / max_stretch, max_stretch]` and the clamp reported.
    pub max_stretch: f64,
    /// Ridge that pulls an axis along which the nodes hardly spread towards
    /// scale 1: `s_a = (sum x x' + r m) / (sum x^2 + r m)` with `m` the mean
    /// of `sum x^2` over the three axes. 0 is the paper's plain least squares.
    pub stretch_ridge: f64,
}

impl Default for PartOptions {
    fn default() -> Self {
        PartOptions {
            rotation: RotationRule::LeastSquares,
            max_rotation_rad: 15f64.to_radians(),
            stretch: true,
            max_stretch: 1.6,
            stretch_ridge: 0.1,
        }
    }
}

/// Which rule actually produced a part's rotation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RotationUsed {
    /// Kabsch.
    LeastSquares,
    /// Eq. (5)-(7).
    LineGradient,
    /// Eq. (5)-(7) was asked for but fewer than two node pairs have an x
    /// extent (eq. 6 undefined), so Kabsch was used.
    LeastSquaresFallback,
    /// No rotation.
    None,
}

/// The result of fitting one part.
#[derive(Clone, Debug, PartialEq)]
pub struct PartFit {
    /// The map `x -> c_q + S R (x - c_p)` (model frame).
    pub map: Affine,
    /// `R`.
    pub rotation: Matrix3<f64>,
    /// Angle of `R`, radians (after any clamp).
    pub rotation_angle: f64,
    /// How `R` was found.
    pub rotation_used: RotationUsed,
    /// `(s_x, s_y, s_z)` after any clamp.
    pub scale: Vector3<f64>,
    /// `c_q - c_p`.
    pub translation: Vector3<f64>,
    /// RMS node distance before (rigid stage) and after the part's map, model units.
    pub rms_before: f64,
    /// See `rms_before`.
    pub rms_after: f64,
    /// Guards that acted: "rotation clamped", "scale clamped (z)".
    pub clamped: Vec<String>,
}

/// Fits one part to its nodes' targets (both in the model frame). Needs at
/// least three nodes; the caller keeps a part with fewer rigid.
pub fn fit_part(nodes: &[Point3<f64>], targets: &[Point3<f64>], options: &PartOptions) -> PartFit {
    let n = nodes.len().max(1) as f64;
    let cp = nodes.iter().map(|p| p.coords).sum::<Vector3<f64>>() / n;
    let cq = targets.iter().map(|p| p.coords).sum::<Vector3<f64>>() / n;
    let pc: Vec<Vector3<f64>> = nodes.iter().map(|p| p.coords - cp).collect();
    let qc: Vec<Vector3<f64>> = targets.iter().map(|p| p.coords - cq).collect();
    let mut clamped = Vec::new();

    let (mut rotation, rotation_used) = match options.rotation {
        RotationRule::None => (Matrix3::identity(), RotationUsed::None),
        RotationRule::LeastSquares => (kabsch(&pc, &qc), RotationUsed::LeastSquares),
        RotationRule::LineGradient => match line_gradient_rotation(&pc, &qc) {
            Some(r) => (r, RotationUsed::LineGradient),
            None => (kabsch(&pc, &qc), RotationUsed::LeastSquaresFallback),
        },
    };
    let mut rot = Rotation3::from_matrix_unchecked(rotation);
    let mut angle = rot.angle();
    if angle > options.max_rotation_rad
        && let Some((axis, _)) = rot.axis_angle()
    {
        rot = Rotation3::from_axis_angle(&axis, options.max_rotation_rad);
        rotation = rot.into_inner();
        angle = options.max_rotation_rad;
        clamped.push(format!(
            "rotation clamped to {:.1} deg",
            options.max_rotation_rad.to_degrees()
        ));
    }

    let rotated: Vec<Vector3<f64>> = pc.iter().map(|p| rotation * p).collect();
    let mut scale = Vector3::repeat(1.0);
    if options.stretch {
        let sxx: Vector3<f64> = rotated.iter().map(|x| x.component_mul(x)).sum();
        let sxq: Vector3<f64> = rotated
            .iter()
            .zip(&qc)
            .map(|(x, q)| x.component_mul(q))
            .sum();
        let ridge = options.stretch_ridge * sxx.sum() / 3.0;
        for a in 0..3 {
            let s = if sxx[a] + ridge > 0.0 {
                (sxq[a] + ridge) / (sxx[a] + ridge)
            } else {
                1.0
            };
            let hi = options.max_stretch.max(1.0); // also turns NaN into 1
            let lo = 1.0 / hi;
            scale[a] = s.clamp(lo, hi);
            if !(lo..=hi).contains(&s) {
                clamped.push(format!("scale {} clamped from {s:.3}", ["x", "y", "z"][a]));
            }
        }
    }
    let linear = Matrix3::from_diagonal(&scale) * rotation;
    let map = Affine {
        linear,
        offset: cq - linear * cp,
    };
    let rms = |f: &dyn Fn(&Point3<f64>) -> Point3<f64>| {
        (nodes
            .iter()
            .zip(targets)
            .map(|(p, q)| (f(p) - q).norm_squared())
            .sum::<f64>()
            / n)
            .sqrt()
    };
    PartFit {
        map,
        rotation,
        rotation_angle: angle,
        rotation_used,
        scale,
        translation: cq - cp,
        rms_before: rms(&|p| *p),
        rms_after: rms(&|p| map.apply(p)),
        clamped,
    }
}

/// Kabsch rotation taking the centred `p` onto the centred `q`.
fn kabsch(p: &[Vector3<f64>], q: &[Vector3<f64>]) -> Matrix3<f64> {
    let pts = |v: &[Vector3<f64>]| v.iter().map(|c| Point3::from(*c)).collect::<Vec<_>>();
    let w = vec![1.0; p.len()];
    crate::rigid::weighted_procrustes(&pts(p), &pts(q), &w, false)
        .map_or(Matrix3::identity(), |(r, _, _)| r)
}

/// Eq. (5)-(7): the rotation minimising, over three node pairs, the squared
/// differences of the gradients `dy/dx` and `dz/dx` of the rotated model
/// line and the required line.
///
/// Eq. (6) divides by the pair's x extent, so it is undefined for a pair
/// with equal x and ill-conditioned near it. We use only pairs whose x
/// extent is at least a quarter of their length, in the model and in the
/// targets, and of those the three with the largest x extent. With fewer
/// than two such pairs (or two parallel ones) the rotation is not
/// determined by the criterion and we return `None`: the caller falls back
/// to the least-squares rotation. The minimisation runs over a rotation
/// vector from the identity (the rigid stage has aligned the part already).
fn line_gradient_rotation(p: &[Vector3<f64>], q: &[Vector3<f64>]) -> Option<Matrix3<f64>> {
    let usable = |d: &Vector3<f64>| d.x.abs() >= 0.25 * d.norm() && d.norm() > 0.0;
    let mut pairs: Vec<(usize, usize, f64)> = Vec::new();
    for i in 0..p.len() {
        for j in i + 1..p.len() {
            let (dp, dq) = (p[j] - p[i], q[j] - q[i]);
            if usable(&dp) && usable(&dq) {
                pairs.push((i, j, dq.x.abs()));
            }
        }
    }
    pairs.sort_by(|a, b| b.2.total_cmp(&a.2));
    pairs.truncate(3);
    let dirs: Vec<Vector3<f64>> = pairs
        .iter()
        .map(|&(i, j, _)| (p[j] - p[i]).normalize())
        .collect();
    let spread = dirs
        .iter()
        .flat_map(|a| dirs.iter().map(move |b| a.cross(b).norm()))
        .fold(0.0, f64::max);
    if pairs.len() < 2 || spread < 0.05 {
        return None;
    }
    let grad = |d: &Vector3<f64>| (d.y / d.x, d.z / d.x);
    let (x, ok) = crate::small_lm::minimize3(Vector3::zeros(), |x, out| {
        out.clear();
        let r = Rotation3::new(*x);
        for &(i, j, _) in &pairs {
            let (gy, gz) = grad(&(r * (p[j] - p[i])));
            let (ty, tz) = grad(&(q[j] - q[i]));
            out.push(gy - ty);
            out.push(gz - tz);
        }
    });
    ok.then(|| Rotation3::new(x).into_inner())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn eye_like() -> Vec<Point3<f64>> {
        // Outer, upper, inner, lower corners of an eye (cm), with some depth.
        vec![
            Point3::new(-4.5, 3.0, 8.5),
            Point3::new(-3.3, 3.5, 9.5),
            Point3::new(-2.0, 3.0, 9.6),
            Point3::new(-3.3, 2.6, 9.4),
        ]
    }

    #[test]
    fn recovers_a_known_part_transform() {
        let nodes = eye_like();
        let truth_r = crate::rigid::euler_rotation(0.05, -0.08, 0.03);
        let truth_s = Vector3::new(1.15, 0.9, 1.0);
        let cp = nodes.iter().map(|p| p.coords).sum::<Vector3<f64>>() / 4.0;
        let shift = Vector3::new(0.3, -0.2, 0.1);
        let targets: Vec<_> = nodes
            .iter()
            .map(|p| {
                Point3::from(
                    cp + shift + Matrix3::from_diagonal(&truth_s) * truth_r * (p.coords - cp),
                )
            })
            .collect();
        for rule in [RotationRule::LeastSquares, RotationRule::LineGradient] {
            let options = PartOptions {
                rotation: rule,
                stretch_ridge: 0.0,
                ..Default::default()
            };
            let fit = fit_part(&nodes, &targets, &options);
            // Per-axis stretch after a rotation is not a rotation-and-stretch in general, but
            // here the targets are exactly S R (p - c) + c + t, so both rules find it.
            // Step 2 runs before step 3, so a stretched target is matched closely, not exactly.
            assert!(
                fit.rms_after < 0.03,
                "{rule:?}: {} {:?}",
                fit.rms_after,
                fit.rotation_used
            );
            assert!(
                fit.rms_after < fit.rms_before * 0.15,
                "{} {}",
                fit.rms_after,
                fit.rms_before
            );
            assert!((fit.translation - shift).norm() < 1e-12);
        }
    }

    #[test]
    fn exact_on_an_exactly_stretched_part() {
        let nodes = eye_like();
        let cp = nodes.iter().map(|p| p.coords).sum::<Vector3<f64>>() / 4.0;
        let s = Vector3::new(1.2, 0.8, 1.1);
        let targets: Vec<_> = nodes
            .iter()
            .map(|p| {
                Point3::from(cp + Vector3::new(1.0, 2.0, 3.0) + s.component_mul(&(p.coords - cp)))
            })
            .collect();
        let fit = fit_part(
            &nodes,
            &targets,
            &PartOptions {
                rotation: RotationRule::None,
                stretch_ridge: 0.0,
                ..Default::default()
            },
        );
        assert!((fit.scale - s).norm() < 1e-12);
        assert!(fit.rms_after < 1e-12);
    }

    #[test]
    fn step_four_returns_to_the_target_centre() {
        let nodes = eye_like();
        let targets: Vec<_> = nodes
            .iter()
            .enumerate()
            .map(|(i, p)| p + Vector3::new(0.4, -0.3 + 0.05 * i as f64, 0.2 * (i % 2) as f64))
            .collect();
        let fit = fit_part(&nodes, &targets, &PartOptions::default());
        let cost = |offset: Vector3<f64>| {
            nodes
                .iter()
                .zip(&targets)
                .map(|(p, q)| (fit.map.apply(p) + offset - q).norm_squared())
                .sum::<f64>()
        };
        let best = cost(Vector3::zeros());
        // Any other translation is worse; returning to the model's own centre is much worse.
        for d in [
            Vector3::x(),
            Vector3::y(),
            Vector3::z(),
            -Vector3::x(),
            -Vector3::y(),
            -Vector3::z(),
        ] {
            assert!(cost(d * 0.01) > best);
        }
        assert!(cost(-fit.translation) > best + 4.0 * fit.translation.norm_squared() * 0.9);
    }

    #[test]
    fn equal_x_pairs_fall_back_to_least_squares() {
        // All nodes in one x = const plane: eq. (6) is undefined for every pair.
        let nodes = vec![
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(0.0, 5.0, 1.0),
            Point3::new(0.0, -3.0, 4.0),
            Point3::new(0.0, 2.0, -2.0),
        ];
        let r = crate::rigid::euler_rotation(0.1, 0.0, 0.0);
        let targets: Vec<_> = nodes.iter().map(|p| Point3::from(r * p.coords)).collect();
        let fit = fit_part(
            &nodes,
            &targets,
            &PartOptions {
                rotation: RotationRule::LineGradient,
                stretch: false,
                ..Default::default()
            },
        );
        assert_eq!(fit.rotation_used, RotationUsed::LeastSquaresFallback);
        assert!(fit.rms_after < 1e-9);
    }

    #[test]
    fn guards_clamp_and_say_so() {
        let nodes = eye_like();
        let cp = nodes.iter().map(|p| p.coords).sum::<Vector3<f64>>() / 4.0;
        let r = crate::rigid::euler_rotation(0.0, 0.0, 0.9); // 52 degrees
        let targets: Vec<_> = nodes
            .iter()
            .map(|p| Point3::from(cp + r * (p.coords - cp) * 3.0))
            .collect();
        let fit = fit_part(&nodes, &targets, &PartOptions::default());
        assert!((fit.rotation_angle - 15f64.to_radians()).abs() < 1e-9);
        assert!(fit.scale.iter().all(|s| *s <= 1.6 + 1e-12));
        assert!(
            fit.clamped.iter().any(|c| c.contains("rotation"))
                && fit.clamped.iter().any(|c| c.contains("scale"))
        );
    }
}
