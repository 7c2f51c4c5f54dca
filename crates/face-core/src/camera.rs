//! Camera models: a calibrated pinhole pair, with the paper's rig of eq. (1)
//! as one constructor.
//!
//! # Frames and units
//! - **Rig frame** (also called *world*): the frame the 3D feature points live
//!   in. For [`Rig::orthogonal_pair`] it is the frame of the paper's Figure 1:
//!   the frontal projection centre `C1` sits at `(b, 0, 0)` and looks along
//!   `+z`, the profile centre `C2` at `(0, 0, b)` (right profile) and looks along
//!   `+x`. `y` points *down*, as the image rows do. Lengths are in the unit of
//!   the baseline `b` (cm in the paper).
//! - **Camera frame**: `x` along the image columns (right), `y` along the image
//!   rows (down), `z` along the optical axis (forward). A point is in front of
//!   the camera when its camera-frame `z > 0`.
//! - **Image**: pixels, origin at the top-left corner of the image, columns to
//!   the right, rows going down.
use nalgebra::{
    Isometry3, Matrix3, Point2, Point3, Rotation3, Translation3, UnitQuaternion, Vector3,
};

/// Which side of the subject the profile photo shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ProfileSide {
    /// The profile photo shows the subject's right side (eq. 1 as written).
    Right,
    /// The profile photo shows the subject's left side: eq. (1) mirrored about
    /// the plane `x = b`.
    Left,
}

/// A calibrated pinhole camera.
///
/// `pixel = (fx * X / Z + cx, fy * Y / Z + cy)` where `(X, Y, Z) =
/// camera_from_rig * point_in_rig` (see the [module docs](self) for axes).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Focal length along the image columns, in pixels.
    pub fx: f64,
    /// Focal length along the image rows, in pixels.
    pub fy: f64,
    /// Principal point column, in pixels.
    pub cx: f64,
    /// Principal point row, in pixels.
    pub cy: f64,
    /// Rigid transform from the rig frame to this camera's frame.
    pub camera_from_rig: Isometry3<f64>,
}

impl Camera {
    /// The point in this camera's frame.
    pub fn point_in_camera(&self, point_in_rig: &Point3<f64>) -> Point3<f64> {
        self.camera_from_rig * point_in_rig
    }

    /// Depth of a rig point along the optical axis (positive in front).
    pub fn depth(&self, point_in_rig: &Point3<f64>) -> f64 {
        self.point_in_camera(point_in_rig).z
    }

    /// Projects a rig point to pixels. Returns `None` for a point that is not
    /// in front of the camera.
    pub fn project(&self, point_in_rig: &Point3<f64>) -> Option<Point2<f64>> {
        let p = self.point_in_camera(point_in_rig);
        (p.z > 0.0)
            .then(|| Point2::new(self.fx * p.x / p.z + self.cx, self.fy * p.y / p.z + self.cy))
    }

    /// The projection centre in the rig frame.
    pub fn centre_in_rig(&self) -> Point3<f64> {
        self.camera_from_rig.inverse() * Point3::origin()
    }

    /// Unit direction (rig frame) of the ray through a pixel.
    pub fn ray_direction_in_rig(&self, pixel: &Point2<f64>) -> Vector3<f64> {
        let d = Vector3::new(
            (pixel.x - self.cx) / self.fx,
            (pixel.y - self.cy) / self.fy,
            1.0,
        );
        (self.camera_from_rig.rotation.inverse() * d).normalize()
    }

    /// The 3x3 rotation part as a matrix (rig to camera).
    pub(crate) fn rotation_matrix(&self) -> Matrix3<f64> {
        self.camera_from_rig
            .rotation
            .to_rotation_matrix()
            .into_inner()
    }
}

/// Two calibrated views of one subject: a frontal and a profile camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rig {
    /// The camera that took the frontal photo.
    pub front: Camera,
    /// The camera that took the profile photo.
    pub profile: Camera,
}

/// Which of the two photos.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum View {
    /// The frontal photo.
    Front,
    /// The profile photo.
    Profile,
}

impl std::fmt::Display for View {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            View::Front => "front",
            View::Profile => "profile",
        })
    }
}

impl Rig {
    /// The paper's two-camera rig, eq. (1):
    ///
    /// ```text
    /// X_F = f (x - b) / z + X_F0      X_P = f (b - z) / x + X_P0
    /// Y_F = f  y      / z + Y_F0      Y_P = f  y      / x + Y_P0
    /// ```
    ///
    /// `focal_px` is `f` in pixels, `baseline` is `b` in the unit of the 3D
    /// points, the principal points are `(X_F0, Y_F0)` and `(X_P0, Y_P0)` in
    /// pixels. With [`ProfileSide::Left`] the profile camera sits at
    /// `(2b, 0, b)` looking along `-x`, i.e. `X_P = f (z - b) / (2b - x) + X_P0`,
    /// `Y_P = f y / (2b - x) + Y_P0`: the mirror image of the right-side rig
    /// about `x = b`, the plane through the frontal camera.
    pub fn orthogonal_pair(
        focal_px: f64,
        baseline: f64,
        front_principal_px: [f64; 2],
        profile_principal_px: [f64; 2],
        side: ProfileSide,
    ) -> Self {
        let b = baseline;
        let front = Camera {
            fx: focal_px,
            fy: focal_px,
            cx: front_principal_px[0],
            cy: front_principal_px[1],
            camera_from_rig: Isometry3::from_parts(
                Translation3::new(-b, 0.0, 0.0),
                UnitQuaternion::identity(),
            ),
        };
        // Rows of the rotation are the camera's right, down and forward axes.
        let (right, forward, centre) = match side {
            ProfileSide::Right => (
                Vector3::new(0.0, 0.0, -1.0),
                Vector3::x(),
                Point3::new(0.0, 0.0, b),
            ),
            ProfileSide::Left => (Vector3::z(), -Vector3::x(), Point3::new(2.0 * b, 0.0, b)),
        };
        let profile = Camera {
            fx: focal_px,
            fy: focal_px,
            cx: profile_principal_px[0],
            cy: profile_principal_px[1],
            camera_from_rig: camera_from_axes(right, Vector3::y(), forward, centre),
        };
        Rig { front, profile }
    }

    /// The camera of one view.
    pub fn camera(&self, view: View) -> &Camera {
        match view {
            View::Front => &self.front,
            View::Profile => &self.profile,
        }
    }
}

/// A camera pose from its axes (in the rig frame) and its projection centre.
pub fn camera_from_axes(
    right: Vector3<f64>,
    down: Vector3<f64>,
    forward: Vector3<f64>,
    centre_in_rig: Point3<f64>,
) -> Isometry3<f64> {
    let r = Matrix3::from_rows(&[right.transpose(), down.transpose(), forward.transpose()]);
    let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix(&r));
    let t = -(rotation * centre_in_rig.coords);
    Isometry3::from_parts(Translation3::from(t), rotation)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn orthogonal_pair_is_equation_one() {
        let (f, b) = (2400.0, 100.0);
        let rig = Rig::orthogonal_pair(f, b, [1000.0, 1500.0], [990.0, 1510.0], ProfileSide::Right);
        let p = Point3::new(97.0, -3.0, 104.0);
        let front = rig.front.project(&p).expect("in front");
        let profile = rig.profile.project(&p).expect("in front");
        assert!((front.x - (f * (-b + p.x) / p.z + 1000.0)).abs() < 1e-9);
        assert!((front.y - (f * p.y / p.z + 1500.0)).abs() < 1e-9);
        assert!((profile.x - (f * (b - p.z) / p.x + 990.0)).abs() < 1e-9);
        assert!((profile.y - (f * p.y / p.x + 1510.0)).abs() < 1e-9);
    }

    #[test]
    fn left_profile_is_the_mirror_of_the_right() {
        let (f, b) = (2000.0, 80.0);
        let right =
            Rig::orthogonal_pair(f, b, [1000.0, 1500.0], [1000.0, 1500.0], ProfileSide::Right);
        let left =
            Rig::orthogonal_pair(f, b, [1000.0, 1500.0], [1000.0, 1500.0], ProfileSide::Left);
        let p = Point3::new(83.0, 2.0, 77.0);
        let mirrored = Point3::new(2.0 * b - p.x, p.y, p.z);
        let l = left.profile.project(&p).expect("in front");
        let r = right.profile.project(&mirrored).expect("in front");
        // The mirror flips the image columns about the principal point.
        assert!((l.x - (2000.0 - r.x)).abs() < 1e-9, "{l} {r}");
        assert!((l.y - r.y).abs() < 1e-9);
        assert!((l.x - (f * (p.z - b) / (2.0 * b - p.x) + 1000.0)).abs() < 1e-9);
        // A face looking at the frontal camera points its nose to the image
        // left in a left profile and to the image right in a right profile.
        let (nose, back) = (Point3::new(b, 0.0, b - 10.0), Point3::new(b, 0.0, b + 10.0));
        assert!(
            left.profile.project(&nose).expect("in front").x
                < left.profile.project(&back).expect("in front").x
        );
        assert!(
            right.profile.project(&nose).expect("in front").x
                > right.profile.project(&back).expect("in front").x
        );
    }

    #[test]
    fn rays_pass_through_their_pixel() {
        let rig = Rig::orthogonal_pair(
            1800.0,
            120.0,
            [800.0, 900.0],
            [820.0, 880.0],
            ProfileSide::Left,
        );
        let p = Point3::new(118.0, 5.0, 123.0);
        for cam in [rig.front, rig.profile] {
            let px = cam.project(&p).expect("in front");
            let c = cam.centre_in_rig();
            let d = cam.ray_direction_in_rig(&px);
            let along = (p - c).dot(&d);
            assert!(((c + d * along) - p).norm() < 1e-9);
            assert!(cam.depth(&p) > 0.0);
        }
    }

    #[test]
    fn behind_the_camera_does_not_project() {
        let rig = Rig::orthogonal_pair(1800.0, 120.0, [0.0, 0.0], [0.0, 0.0], ProfileSide::Right);
        assert!(rig.front.project(&Point3::new(0.0, 0.0, -5.0)).is_none());
    }
}
