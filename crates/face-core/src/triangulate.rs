//! Triangulation of feature points seen in both photos.
//!
//! First the paper's linear least squares (eq. 1 multiplied out: two linear
//! equations per view, four equations in the three unknowns `x, y, z`), then a
//! Gauss-Newton refinement that minimises the reprojection error in pixels in
//! both views, which is what the measurements' noise actually lives in.
use nalgebra::{Matrix3, Matrix4x3, Point2, Point3, RowVector3, Vector3, Vector4};

use crate::camera::{Camera, Rig, View};

/// Why a point could not be triangulated.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum TriangulateError {
    /// An input coordinate is NaN or infinite.
    #[error("pixel coordinates must be finite numbers")]
    NonFinite,
    /// The two rays are (nearly) parallel: the point's depth is undetermined.
    #[error("the two viewing rays are parallel, so the point's depth is undetermined")]
    ParallelRays,
    /// A mark's standard deviation is zero or negative.
    #[error("a mark's standard deviation must be positive")]
    NonPositiveSd,
    /// The point lands behind one of the cameras.
    #[error("the point lies behind the {0} camera")]
    BehindCamera(View),
}

/// A point triangulated from both views.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Triangulated {
    /// The refined position in the rig frame.
    pub point_in_rig: Point3<f64>,
    /// The paper's linear least-squares solution, before refinement.
    pub linear_in_rig: Point3<f64>,
    /// Reprojection error of the refined point in the frontal and the profile
    /// image, in pixels.
    pub residual_px: [f64; 2],
}

/// Triangulates one point seen at `front_px` and `profile_px`.
///
/// Precondition: the pixels are finite and the rays not parallel; both views
/// must see the point in front of their camera.
pub fn triangulate(
    rig: &Rig,
    front_px: Point2<f64>,
    profile_px: Point2<f64>,
) -> Result<Triangulated, TriangulateError> {
    triangulate_weighted(rig, front_px, profile_px, [1.0, 1.0])
}

/// As [`triangulate`], each view's mark of standard deviation `sd_px`
/// (pixels): the maximum-likelihood point, nearer the ray of the surer mark.
pub fn triangulate_weighted(
    rig: &Rig,
    front_px: Point2<f64>,
    profile_px: Point2<f64>,
    sd_px: [f64; 2],
) -> Result<Triangulated, TriangulateError> {
    if !(front_px
        .coords
        .iter()
        .chain(profile_px.coords.iter())
        .chain(&sd_px)
        .all(|c| c.is_finite()))
    {
        return Err(TriangulateError::NonFinite);
    }
    if !sd_px.iter().all(|&sd| sd > 0.0) {
        return Err(TriangulateError::NonPositiveSd);
    }
    // Relative to the surer: marks alike weigh exactly as unweighted ones.
    let surer = sd_px[0].min(sd_px[1]);
    let marks = [(front_px, sd_px[0] / surer), (profile_px, sd_px[1] / surer)];
    let linear = linear(rig, marks)?;
    check_in_front(rig, &linear)?;
    let refined = refine(rig, linear, marks);
    check_in_front(rig, &refined)?;
    let residual = |cam: &Camera, px: Point2<f64>| {
        cam.project(&refined)
            .map_or(f64::INFINITY, |p| (p - px).norm())
    };
    Ok(Triangulated {
        point_in_rig: refined,
        linear_in_rig: linear,
        residual_px: [
            residual(&rig.front, front_px),
            residual(&rig.profile, profile_px),
        ],
    })
}

/// The paper's linear least squares: for each view, `(u - cx) Z = fx X` and
/// `(v - cy) Z = fy Y` with `(X, Y, Z)` the point in that camera's frame,
/// linear in the rig coordinates. For [`Rig::orthogonal_pair`] these are
/// exactly eq. (1) multiplied by the denominators.
pub fn triangulate_linear(
    rig: &Rig,
    front_px: Point2<f64>,
    profile_px: Point2<f64>,
) -> Result<Point3<f64>, TriangulateError> {
    linear(rig, [(front_px, 1.0), (profile_px, 1.0)])
}

/// The linear least squares with each view's rows over its mark's
/// standard deviation (relative: 1 for the surer).
fn linear(rig: &Rig, marks: [(Point2<f64>, f64); 2]) -> Result<Point3<f64>, TriangulateError> {
    let mut a = Matrix4x3::zeros();
    let mut rhs = Vector4::zeros();
    for (k, (cam, (px, sd))) in [&rig.front, &rig.profile]
        .into_iter()
        .zip(marks)
        .enumerate()
    {
        let r = cam.rotation_matrix();
        let t = cam.camera_from_rig.translation.vector;
        let (du, dv) = (px.x - cam.cx, px.y - cam.cy);
        // Scale rows by 1/f so that both views weigh alike whatever their
        // focal length, then by the mark's certainty.
        let row_u: RowVector3<f64> = (r.row(2) * du - r.row(0) * cam.fx) / cam.fx / sd;
        let row_v: RowVector3<f64> = (r.row(2) * dv - r.row(1) * cam.fy) / cam.fy / sd;
        a.set_row(2 * k, &row_u);
        a.set_row(2 * k + 1, &row_v);
        rhs[2 * k] = (cam.fx * t.x - du * t.z) / cam.fx / sd;
        rhs[2 * k + 1] = (cam.fy * t.y - dv * t.z) / cam.fy / sd;
    }
    let ata: Matrix3<f64> = a.transpose() * a;
    let eig = ata.symmetric_eigenvalues();
    let (lo, hi) = (eig.min(), eig.max());
    if !(hi > 0.0) || lo <= hi * 1e-12 {
        return Err(TriangulateError::ParallelRays);
    }
    let x = ata
        .cholesky()
        .ok_or(TriangulateError::ParallelRays)?
        .solve(&(a.transpose() * rhs));
    if !x.iter().all(|c| c.is_finite()) {
        return Err(TriangulateError::NonFinite);
    }
    Ok(Point3::from(x))
}

fn check_in_front(rig: &Rig, p: &Point3<f64>) -> Result<(), TriangulateError> {
    for view in [View::Front, View::Profile] {
        if !(rig.camera(view).depth(p) > 0.0) {
            return Err(TriangulateError::BehindCamera(view));
        }
    }
    Ok(())
}

/// Gauss-Newton on the reprojection error of one point in both views, each
/// over its mark's (relative) standard deviation, from the linear solution. Stops
/// after a few steps or when the step is below `1e-12` of the camera
/// distance.
fn refine(rig: &Rig, start: Point3<f64>, marks: [(Point2<f64>, f64); 2]) -> Point3<f64> {
    let mut p = start;
    for _ in 0..8 {
        let mut jtj = Matrix3::zeros();
        let mut jtr = Vector3::zeros();
        for (cam, (px, sd)) in [&rig.front, &rig.profile].into_iter().zip(marks) {
            let (r, j) = projection_residual_and_jacobian(cam, &p, px);
            let w = 1.0 / (sd * sd);
            jtj += j.transpose() * j * w;
            jtr += j.transpose() * r * w;
        }
        let Some(step) = jtj.cholesky().map(|c| c.solve(&-jtr)) else {
            break;
        };
        let scale = (rig.front.centre_in_rig() - p).norm().max(1e-12);
        p += step;
        if step.norm() <= 1e-12 * scale {
            break;
        }
    }
    p
}

/// Reprojection residual (projected minus measured, pixels) and its Jacobian
/// with respect to the rig point.
pub(crate) fn projection_residual_and_jacobian(
    cam: &Camera,
    p: &Point3<f64>,
    px: Point2<f64>,
) -> (nalgebra::Vector2<f64>, nalgebra::Matrix2x3<f64>) {
    let r = cam.rotation_matrix();
    let q = cam.point_in_camera(p);
    let iz = 1.0 / q.z;
    let res = nalgebra::Vector2::new(
        cam.fx * q.x * iz + cam.cx - px.x,
        cam.fy * q.y * iz + cam.cy - px.y,
    );
    let du = (r.row(0) - r.row(2) * (q.x * iz)) * (cam.fx * iz);
    let dv = (r.row(1) - r.row(2) * (q.y * iz)) * (cam.fy * iz);
    (res, nalgebra::Matrix2x3::from_rows(&[du, dv]))
}

/// A viewing ray in the rig frame: `origin + t * direction`, `t >= 0`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    /// The camera's projection centre.
    pub origin: Point3<f64>,
    /// Unit direction.
    pub direction: Vector3<f64>,
}

impl Ray {
    /// The ray through a pixel of one camera.
    pub fn through(cam: &Camera, px: Point2<f64>) -> Self {
        Ray {
            origin: cam.centre_in_rig(),
            direction: cam.ray_direction_in_rig(&px),
        }
    }

    /// The point of the ray closest to `p`.
    pub fn closest_point(&self, p: &Point3<f64>) -> Point3<f64> {
        self.origin + self.direction * (p - self.origin).dot(&self.direction).max(0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::ProfileSide;

    fn rig() -> Rig {
        Rig::orthogonal_pair(
            2400.0,
            100.0,
            [1000.0, 1500.0],
            [1000.0, 1500.0],
            ProfileSide::Right,
        )
    }

    #[test]
    fn noise_free_points_are_exact() {
        for side in [ProfileSide::Right, ProfileSide::Left] {
            let rig = Rig::orthogonal_pair(3100.0, 70.0, [990.0, 1490.0], [1010.0, 1520.0], side);
            for p in [
                Point3::new(70.0, 0.0, 70.0),
                Point3::new(62.0, -9.0, 74.0),
                Point3::new(79.0, 12.0, 66.0),
            ] {
                let t = triangulate(
                    &rig,
                    rig.front.project(&p).unwrap(),
                    rig.profile.project(&p).unwrap(),
                )
                .unwrap();
                // 1e-6 of a 25 cm head.
                assert!(
                    (t.point_in_rig - p).norm() < 25e-6,
                    "{side:?} {p} {}",
                    t.point_in_rig
                );
                assert!((t.linear_in_rig - p).norm() < 25e-6);
                assert!(t.residual_px[0] < 1e-6 && t.residual_px[1] < 1e-6);
            }
        }
    }

    #[test]
    fn a_second_view_at_70_degrees_is_just_another_pose() {
        use crate::camera::camera_from_axes;
        let front = rig().front;
        // A camera 100 cm from the subject at (100, 0, 100), 70 degrees round from the front.
        let (s, c) = 70f64.to_radians().sin_cos();
        let subject = Point3::new(100.0, 0.0, 100.0);
        let forward = Vector3::new(s, 0.0, c);
        let centre = subject - forward * 100.0;
        let right = Vector3::y().cross(&forward);
        let profile = crate::camera::Camera {
            camera_from_rig: camera_from_axes(right, Vector3::y(), forward, centre),
            ..front
        };
        let rig = Rig { front, profile };
        let p = Point3::new(103.0, -5.0, 96.0);
        let t = triangulate(
            &rig,
            rig.front.project(&p).unwrap(),
            rig.profile.project(&p).unwrap(),
        )
        .unwrap();
        assert!((t.point_in_rig - p).norm() < 25e-6);
    }

    #[test]
    fn refinement_lowers_the_pixel_error() {
        let rig = rig();
        let p = Point3::new(96.0, 4.0, 103.0);
        let (f, s) = (
            rig.front.project(&p).unwrap(),
            rig.profile.project(&p).unwrap(),
        );
        let (f, s) = (
            f + nalgebra::Vector2::new(1.5, -0.7),
            s + nalgebra::Vector2::new(-1.1, 1.3),
        );
        let t = triangulate(&rig, f, s).unwrap();
        let err = |q: &Point3<f64>| {
            (rig.front.project(q).unwrap() - f).norm_squared()
                + (rig.profile.project(q).unwrap() - s).norm_squared()
        };
        assert!(err(&t.point_in_rig) <= err(&t.linear_in_rig) + 1e-12);
        // Perturbing the refined point never lowers its pixel error.
        for d in [Vector3::x(), Vector3::y(), Vector3::z()] {
            assert!(err(&(t.point_in_rig + d * 1e-4)) >= err(&t.point_in_rig));
            assert!(err(&(t.point_in_rig - d * 1e-4)) >= err(&t.point_in_rig));
        }
    }

    #[test]
    fn the_surer_mark_holds_the_point_to_its_ray() {
        let rig = rig();
        let p = Point3::new(96.0, 4.0, 103.0);
        let f = rig.front.project(&p).unwrap();
        // The profile mark 30 px too low: both marks see the height.
        let s = rig.profile.project(&p).unwrap() + nalgebra::Vector2::new(0.0, 30.0);
        let plain = triangulate(&rig, f, s).unwrap();
        assert_eq!(triangulate_weighted(&rig, f, s, [3.0, 3.0]), Ok(plain));
        let sure = triangulate_weighted(&rig, f, s, [2.0, 20.0]).unwrap();
        assert!(plain.residual_px[0] > 10.0, "{:?}", plain.residual_px);
        // Its share of the disagreement goes as the squares of the deviations.
        assert!(sure.residual_px[0] < 0.5, "{:?}", sure.residual_px);
        assert!(sure.residual_px[1] > 29.0, "{:?}", sure.residual_px);
        assert_eq!(
            triangulate_weighted(&rig, f, s, [0.0, 1.0]),
            Err(TriangulateError::NonPositiveSd)
        );
        assert_eq!(
            triangulate_weighted(&rig, f, s, [1.0, f64::NAN]),
            Err(TriangulateError::NonFinite)
        );
    }

    #[test]
    fn bad_input_is_an_error() {
        let rig = rig();
        let ok = Point2::new(1000.0, 1500.0);
        assert_eq!(
            triangulate(&rig, Point2::new(f64::NAN, 0.0), ok),
            Err(TriangulateError::NonFinite)
        );
        assert_eq!(
            triangulate(&rig, ok, Point2::new(0.0, f64::INFINITY)),
            Err(TriangulateError::NonFinite)
        );
        // A front pixel far to the right and a profile pixel meeting it behind the profile camera.
        let p = Point3::new(-50.0, 0.0, 100.0);
        let front = rig.front.project(&p).unwrap();
        let mirrored_profile = Point2::new(2.0 * 1000.0 - 1000.0, 1500.0);
        assert!(matches!(
            triangulate(&rig, front, mirrored_profile),
            Err(TriangulateError::BehindCamera(_))
        ));
        // Two parallel rays: a rig whose cameras look the same way.
        let mut parallel = rig;
        parallel.profile = parallel.front;
        assert_eq!(
            triangulate(&parallel, ok, ok),
            Err(TriangulateError::ParallelRays)
        );
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let rig = Rig::orthogonal_pair(
            2000.0,
            90.0,
            [900.0, 1400.0],
            [1100.0, 1300.0],
            ProfileSide::Left,
        );
        let p = Point3::new(87.0, 3.0, 95.0);
        let px = Point2::new(950.0, 1450.0);
        for cam in [rig.front, rig.profile] {
            let (_, j) = projection_residual_and_jacobian(&cam, &p, px);
            for k in 0..3 {
                let h = 1e-6;
                let mut d = Vector3::zeros();
                d[k] = h;
                let (rp, _) = projection_residual_and_jacobian(&cam, &(p + d), px);
                let (rm, _) = projection_residual_and_jacobian(&cam, &(p - d), px);
                let fd = (rp - rm) / (2.0 * h);
                assert!(
                    (fd - j.column(k)).norm() < 1e-5 * (1.0 + fd.norm()),
                    "{fd} {}",
                    j.column(k)
                );
            }
        }
    }

    #[test]
    fn closest_point_on_ray() {
        let ray = Ray {
            origin: Point3::origin(),
            direction: Vector3::z(),
        };
        assert_eq!(
            ray.closest_point(&Point3::new(3.0, 4.0, 5.0)),
            Point3::new(0.0, 0.0, 5.0)
        );
    }
}
