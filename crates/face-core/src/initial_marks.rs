//! Where a photo's points start. The user clicks a few anchors (the outer
//! eye corners and the chin in the front photo, the nose tip and the chin in
//! the profile); every other point is the head as a phone would photograph
//! it, moved, turned and scaled onto those clicks. The user then only
//! corrects them.
use crate::camera::{ProfileSide, Rig, View};
use crate::model::Model;
use nalgebra::{Matrix3, Point2, Point3, Vector2, Vector3};

/// The features clicked first in a view, in order, with how to find them:
/// in the front photo both outer eye corners (the roll) and the chin; in
/// the profile the nose tip, the chin and the visible eye's outer corner
/// (how far round the side the photo was taken).
pub fn anchors(view: View, side: ProfileSide) -> Vec<(&'static str, &'static str)> {
    match (view, side) {
        (View::Front, _) => vec![
            (
                "eye_r_outer",
                "the outer corner of the subject's right eye (on the image's left)",
            ),
            (
                "eye_l_outer",
                "the outer corner of the subject's left eye (on the image's right)",
            ),
            ("chin", "the lowest point of the chin"),
        ],
        (View::Profile, side) => vec![
            ("nose_tip", "the tip of the nose"),
            ("chin", "the lowest point of the chin"),
            match side {
                ProfileSide::Right => ("eye_r_outer", "the outer corner of the eye"),
                ProfileSide::Left => ("eye_l_outer", "the outer corner of the eye"),
            },
        ],
    }
}

/// The features normally visible in a view, as indices into the model's.
pub fn expected(model: &Model, view: View, side: ProfileSide) -> impl Iterator<Item = usize> + '_ {
    (0..model.features.len()).filter(move |&i| model.features[i].visible(view, side))
}

/// A photo: which view, its size, its lens (pixels) and the profile's side.
#[derive(Clone, Copy, Debug)]
pub struct Photo {
    /// The view.
    pub view: View,
    /// Width and height in pixels.
    pub size: [u32; 2],
    /// The focal length in pixels.
    pub focal_px: f64,
    /// The side the profile shows.
    pub side: ProfileSide,
}

/// How a photo is taken: the head turned by `yaw` (radians, about the
/// vertical) from facing the camera or showing it its side, at the
/// distance at which it fills `fill` of the image's height.
#[derive(Clone, Copy, Debug)]
pub struct Shot {
    /// Radians about the vertical.
    pub yaw: f64,
    /// The head's height over the image's.
    pub fill: f64,
}

impl Default for Shot {
    fn default() -> Self {
        Shot {
            yaw: 0.0,
            fill: 0.4,
        }
    }
}

/// A head's bounding box (model frame).
#[derive(Clone, Copy)]
struct Bounds {
    lo: Point3<f64>,
    hi: Point3<f64>,
}

impl Bounds {
    fn of(head: &[Point3<f64>]) -> Bounds {
        let (mut lo, mut hi) = (Point3::from([f64::MAX; 3]), Point3::from([f64::MIN; 3]));
        for p in head {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        Bounds { lo, hi }
    }
}

/// How a photo taken as a shot sees the head: its camera's rotation from
/// the model frame, the head's centre, its distance and the lens.
struct Lens {
    camera: Matrix3<f64>,
    centre: Point3<f64>,
    distance: f64,
    focal_px: f64,
    middle: Vector2<f64>,
}

impl Lens {
    /// `photo` of a head (model frame: x to the subject's left, y up, z out
    /// of the face) whose bounding box is `bounds`, taken as `shot`.
    fn new(bounds: &Bounds, photo: &Photo, shot: Shot) -> Lens {
        let Bounds { lo, hi } = *bounds;
        let [w, h] = photo.size.map(f64::from);
        let focal_px = photo.focal_px;
        // Camera axes (right, down, forward) in the model frame.
        let (right, forward) = match (photo.view, photo.side) {
            (View::Front, _) => (Vector3::x(), -Vector3::z()),
            (View::Profile, ProfileSide::Right) => (Vector3::z(), Vector3::x()),
            (View::Profile, ProfileSide::Left) => (-Vector3::z(), -Vector3::x()),
        };
        let turn = nalgebra::Rotation3::from_axis_angle(&Vector3::y_axis(), shot.yaw);
        Lens {
            camera: Matrix3::from_rows(&[
                right.transpose(),
                -Vector3::y().transpose(),
                forward.transpose(),
            ]) * turn.matrix(),
            centre: nalgebra::center(&lo, &hi),
            distance: focal_px * (hi.y - lo.y).max(1e-9) / (shot.fill.max(1e-3) * h),
            focal_px,
            middle: Vector2::new(w / 2.0, h / 2.0),
        }
    }

    /// A point of the head in the camera's frame.
    fn in_camera(&self, p: &Point3<f64>) -> Vector3<f64> {
        self.camera * (p - self.centre) + Vector3::z() * self.distance
    }

    /// A point of the head in the photo (pixels).
    fn project(&self, p: &Point3<f64>) -> Point2<f64> {
        let c = self.in_camera(p);
        Point2::from(self.middle + self.focal_px * Vector2::new(c.x / c.z, c.y / c.z))
    }
}

/// The expected features of `head` (model frame; `normals` its vertex
/// normals) as `photo` shows them when taken as `shot`, through the photo's
/// lens; a feature whose surface faces away from the camera is left out.
pub fn photographed(
    model: &Model,
    head: &[Point3<f64>],
    normals: &[Vector3<f64>],
    photo: &Photo,
    shot: Shot,
) -> Vec<(String, Point2<f64>)> {
    through(
        &Lens::new(&Bounds::of(head), photo, shot),
        model,
        head,
        normals,
        photo,
    )
}

/// [`photographed`], through `lens`.
fn through(
    lens: &Lens,
    model: &Model,
    head: &[Point3<f64>],
    normals: &[Vector3<f64>],
    photo: &Photo,
) -> Vec<(String, Point2<f64>)> {
    expected(model, photo.view, photo.side)
        .filter_map(|i| {
            let feature = &model.features[i];
            let v = feature.vertex as usize;
            // Facing away: the ray to the camera leaves the surface's back.
            let to_camera = -lens.in_camera(&head[v]).normalize();
            if normals
                .get(v)
                .is_some_and(|n| (lens.camera * n).dot(&to_camera) < -0.1)
            {
                return None;
            }
            Some((feature.name.clone(), lens.project(&head[v])))
        })
        .collect()
}

/// Whether a layout may turn the head in the image: a front photo's eye
/// corners fix its roll; the profile's anchors do not (the line from nose
/// tip to chin leans with the person's profile), and a phone is held upright.
pub fn may_turn(view: View) -> bool {
    view == View::Front
}

/// A 2D similarity: `p -> b0 + z (p - a0)` with `z = (c, s)` a complex number.
#[derive(Clone, Copy, Debug)]
struct Similarity {
    a0: Vector2<f64>,
    b0: Vector2<f64>,
    c: f64,
    s: f64,
}

impl Similarity {
    /// The least-squares similarity taking each pair's first point onto its
    /// second (turning only where `turn`), and the sum of squared misses.
    fn fit(pairs: &[(Point2<f64>, Point2<f64>)], turn: bool) -> Option<(Similarity, f64)> {
        if pairs.len() < 2 {
            return None;
        }
        let k = pairs.len() as f64;
        let a0 = pairs
            .iter()
            .fold(Vector2::zeros(), |s, (a, _)| s + a.coords)
            / k;
        let b0 = pairs
            .iter()
            .fold(Vector2::zeros(), |s, (_, b)| s + b.coords)
            / k;
        let (mut c, mut s, mut norm) = (0.0, 0.0, 0.0);
        for (a, b) in pairs {
            let (a, b) = (a.coords - a0, b.coords - b0);
            c += a.x * b.x + a.y * b.y;
            s += a.x * b.y - a.y * b.x;
            norm += a.norm_squared();
        }
        if norm < 1e-12 {
            return None;
        }
        let map = Similarity {
            a0,
            b0,
            c: c / norm,
            s: if turn { s / norm } else { 0.0 },
        };
        let miss = pairs
            .iter()
            .map(|(a, b)| (map.apply(*a) - b).norm_squared())
            .sum();
        Some((map, miss))
    }

    fn apply(&self, p: Point2<f64>) -> Point2<f64> {
        let d = p.coords - self.a0;
        Point2::from(
            self.b0 + Vector2::new(self.c * d.x - self.s * d.y, self.s * d.x + self.c * d.y),
        )
    }
}

/// The pairs (point, target) of the features named in both.
fn pairs(
    points: &[(String, Point2<f64>)],
    to: &[(String, Point2<f64>)],
) -> Vec<(Point2<f64>, Point2<f64>)> {
    to.iter()
        .filter_map(|(n, q)| Some((points.iter().find(|(m, _)| m == n)?.1, *q)))
        .collect()
}

/// `points` moved by `map`, and the placed points `to` where the user put
/// them.
fn onto(
    points: Vec<(String, Point2<f64>)>,
    map: &Similarity,
    to: &[(String, Point2<f64>)],
) -> Vec<(String, Point2<f64>)> {
    points
        .into_iter()
        .filter(|(n, _)| !to.iter().any(|(m, _)| m == n))
        .map(|(n, p)| (n, map.apply(p)))
        .chain(to.iter().cloned())
        .collect()
}

/// How far from its side a profile photo may have been taken, radians:
/// the yaws a profile layout tries (phone photos: 70 to 110 degrees round).
const YAW_RANGE: f64 = 0.6;

/// The expected features of `head` as `photo` shows them, moved onto the
/// placed points `to` by a 2D similarity. The head is photographed from
/// the distance at which it is as large as the placed points say, so that
/// the layout's perspective is the lens's (a layout drawn from farther and
/// scaled up looks like a longer lens, and the camera estimate would then
/// doubt a right focal length). In the profile, of the head turned by each
/// yaw in the range, the one whose placed features land closest to `to`
/// (nose tip, chin and eye corner tell how far round the side the photo
/// was taken). A front photo is taken facing the face, and its anchors
/// (eye corners, chin) tell its yaw poorly: not searched (tests/layout.rs:
/// searching doubled the front's 90th percentile error). None with fewer
/// than two placed features.
pub fn laid_out(
    model: &Model,
    head: &[Point3<f64>],
    photo: &Photo,
    to: &[(String, Point2<f64>)],
) -> Option<Vec<(String, Point2<f64>)>> {
    laid_out_with(model, head, photo, to, &[])
}

/// [`laid_out`], with `also` placed beside the features: points of `head`
/// (model frame) that are no feature, and where the photo shows them (a
/// detector's find, such as the ear in a profile).
pub fn laid_out_with(
    model: &Model,
    head: &[Point3<f64>],
    photo: &Photo,
    to: &[(String, Point2<f64>)],
    also: &[(Point3<f64>, Point2<f64>)],
) -> Option<Vec<(String, Point2<f64>)>> {
    let turn = may_turn(photo.view);
    // Fitted on every expected feature (the placed ones are seen, whatever
    // the generic head's surface says) and on `also`; laid out only where
    // it faces the camera.
    let bounds = Bounds::of(head);
    let matches = |shot: Shot| {
        let lens = Lens::new(&bounds, photo, shot);
        let mut p = pairs(&through(&lens, model, head, &[], photo), to);
        p.extend(also.iter().map(|(a, b)| (lens.project(a), *b)));
        p
    };
    // The shot whose size matches the placed points, and its miss.
    let sized = |yaw: f64| -> Option<(f64, Shot)> {
        let mut shot = Shot {
            yaw,
            ..Shot::default()
        };
        let mut miss = f64::INFINITY;
        for _ in 0..3 {
            let (map, m) = Similarity::fit(&matches(shot), turn)?;
            shot.fill *= map.c.hypot(map.s);
            miss = m;
        }
        Some((miss, shot))
    };
    // Three matches fix a yaw (6 equations); two fix a similarity only.
    let steps = if photo.view == View::Profile && matches(Shot::default()).len() >= 3 {
        24
    } else {
        0
    };
    let (_, shot) = (-steps..=steps)
        .filter_map(|k| sized(YAW_RANGE * f64::from(k) / f64::from(steps.max(1))))
        .min_by(|a, b| a.0.total_cmp(&b.0))?;
    let normals = crate::io::export::vertex_normals(head, &model.mesh.triangles);
    let (map, _) = Similarity::fit(&matches(shot), turn)?;
    let seen = through(
        &Lens::new(&bounds, photo, shot),
        model,
        head,
        &normals,
        photo,
    );
    Some(onto(seen, &map, to))
}

/// The expected features of a view where an adapted head and the cameras
/// it was adapted on exist: its nodes projected.
pub fn projected(
    model: &Model,
    vertices: &[Point3<f64>],
    rig: &Rig,
    photo: &Photo,
) -> Vec<(String, Point2<f64>)> {
    let camera = rig.camera(photo.view);
    expected(model, photo.view, photo.side)
        .filter_map(|i| {
            let f = &model.features[i];
            Some((
                f.name.clone(),
                camera.project(&vertices[f.vertex as usize])?,
            ))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::output::shipped_head;

    fn get(marks: &[(String, Point2<f64>)], n: &str) -> Point2<f64> {
        marks.iter().find(|(k, _)| k == n).map(|(_, p)| *p).unwrap()
    }

    #[test]
    fn a_photographed_head_is_upright_inside_the_image_and_faces_its_way() {
        let head = shipped_head().unwrap();
        let m = &head.model;
        for side in [ProfileSide::Right, ProfileSide::Left] {
            for view in [View::Front, View::Profile] {
                let photo = Photo {
                    view,
                    size: [1000, 1400],
                    focal_px: 1200.0,
                    side,
                };
                let marks = photographed(m, &m.mesh.positions, &[], &photo, Shot::default());
                assert_eq!(marks.len(), expected(m, view, side).count(), "{view}");
                for (name, p) in &marks {
                    assert!(
                        p.x > 0.0 && p.x < 1000.0 && p.y > 0.0 && p.y < 1400.0,
                        "{view} {name} {p}"
                    );
                }
                assert!(
                    get(&marks, "chin").y > get(&marks, "nose_tip").y,
                    "{view}: upright"
                );
                let span = get(&marks, "chin").y - get(&marks, "head_top").y;
                assert!(
                    span > 0.25 * 1400.0 && span < 0.45 * 1400.0,
                    "{view}: {span}"
                );
                match (view, side) {
                    (View::Front, _) => assert!(
                        get(&marks, "eye_r_outer").x < get(&marks, "eye_l_outer").x,
                        "the subject's right eye is on the image's left"
                    ),
                    (View::Profile, ProfileSide::Right) => {
                        assert!(get(&marks, "nose_tip").x > get(&marks, "jaw_r_angle").x)
                    }
                    (View::Profile, ProfileSide::Left) => {
                        assert!(get(&marks, "nose_tip").x < get(&marks, "jaw_l_angle").x)
                    }
                }
            }
        }
    }

    #[test]
    fn the_anchors_carry_every_point_by_one_similarity() {
        let named = |v: &[(f64, f64)]| -> Vec<(String, Point2<f64>)> {
            v.iter()
                .enumerate()
                .map(|(i, (x, y))| (format!("p{i}"), Point2::new(*x, *y)))
                .collect()
        };
        let points = named(&[(0.0, 0.0), (10.0, 0.0), (0.0, 10.0), (5.0, 5.0)]);
        // Scaled 2x, turned 90 degrees, moved by (100, 50): (x, y) -> (100 - 2y, 50 + 2x).
        let to = vec![
            ("p0".to_string(), Point2::new(100.0, 50.0)),
            ("p1".to_string(), Point2::new(100.0, 70.0)),
        ];
        let moved_by = |to: &[(String, Point2<f64>)], turn| {
            let (map, _) = Similarity::fit(&pairs(&points, to), turn)?;
            Some(onto(points.clone(), &map, to))
        };
        let moved = moved_by(&to, true).unwrap();
        assert!((get(&moved, "p2") - Point2::new(80.0, 50.0)).norm() < 1e-9);
        assert!((get(&moved, "p3") - Point2::new(90.0, 60.0)).norm() < 1e-9);
        assert!(
            moved_by(&to[..1], true).is_none(),
            "one anchor fixes no scale"
        );
        // Upright: anchors a little turned are met by scale and shift only.
        let tilted = [
            ("p0".to_string(), Point2::new(100.0, 50.0)),
            ("p1".to_string(), Point2::new(120.0, 52.0)),
        ];
        let upright = moved_by(&tilted, false).unwrap();
        let d = get(&upright, "p3") - get(&upright, "p2");
        assert!((d.x + d.y).abs() < 1e-9 && d.x > 0.0, "not turned: {d}");
        // Three anchors that disagree: least squares, and the anchors exact.
        let mut three = to.clone();
        three.push(("p2".to_string(), Point2::new(81.0, 49.0)));
        let moved = moved_by(&three, true).unwrap();
        assert_eq!(get(&moved, "p2"), Point2::new(81.0, 49.0));
        assert!((get(&moved, "p3") - Point2::new(90.0, 60.0)).norm() < 1.0);
    }

    #[test]
    fn a_point_off_the_midline_turns_the_profile_layout() {
        let head = shipped_head().unwrap();
        let m = &head.model;
        let g = &m.mesh.positions;
        let photo = Photo {
            view: View::Profile,
            size: [1500, 2000],
            focal_px: 2400.0,
            side: ProfileSide::Right,
        };
        let normals = crate::io::export::vertex_normals(g, &m.mesh.triangles);
        // The generic head photographed 0.31 radians (18 degrees) round from
        // its side towards its front; the subject's right ear: the point
        // farthest to the right at the eyes' height.
        let shot = Shot {
            yaw: -0.31,
            ..Shot::default()
        };
        let truth = photographed(m, g, &[], &photo, shot);
        let seen = photographed(m, g, &normals, &photo, shot);
        let ear = (0..g.len())
            .filter(|&i| (0.0..5.0).contains(&g[i].y))
            .min_by(|&a, &b| g[a].x.total_cmp(&g[b].x))
            .unwrap();
        let at_ear = Lens::new(&Bounds::of(g), &photo, shot).project(&g[ear]);
        let anchors: Vec<(String, Point2<f64>)> = ["nose_tip", "chin"]
            .iter()
            .map(|n| (n.to_string(), get(&truth, n)))
            .collect();
        // How far a laid-out point is from the truth (a point left out as
        // facing away is missed).
        let miss = |laid: &[(String, Point2<f64>)], n: &str| {
            let at = laid.iter().find(|(k, _)| k == n);
            at.map_or(f64::INFINITY, |(_, p)| (p - get(&truth, n)).norm())
        };
        let turned = laid_out_with(m, g, &photo, &anchors, &[(g[ear], at_ear)]).unwrap();
        let square = laid_out(m, g, &photo, &anchors).unwrap();
        for n in ["eye_r_outer", "jaw_r_angle", "mouth_r"] {
            assert!(seen.iter().any(|(k, _)| k == n), "{n} faces the camera");
            assert!(miss(&turned, n) < 2.0, "{n}: {} px", miss(&turned, n));
            assert!(miss(&square, n) > 10.0, "{n}: {} px", miss(&square, n));
        }
    }
}
