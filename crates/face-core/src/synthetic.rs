//! Synthetic people with a known 3D shape, photographed by a known camera:
//! the ground truth that the tests and the accuracy table measure against.
//!
//! A person is the ICT-FaceKit neutral head plus `sum_k w_k mode_k` with
//! `w_k ~ N(0, spread^2)`; the head is turned by a random rotation of up to
//! `max_turn_deg`, placed in front of the paper's rig and its feature
//! vertices projected, with Gaussian pixel noise. The frontal view sees every
//! feature but `head_back`; the profile sees the midline and its own side.
pub mod photo;

use std::collections::BTreeMap;

use nalgebra::{Matrix3, Point2, Point3, Rotation3, Unit, Vector2, Vector3};

use crate::adapt::Views;
use crate::border::Affine;
use crate::camera::{ProfileSide, Rig, View};
use crate::io::ict::IctData;
use crate::layout::{Layout, PartSpec, layout_parts};
use crate::model::{Model, ModelError};

/// SplitMix64: a small, seedable, portable random stream.
#[derive(Clone, Debug)]
pub struct Rng(u64);

impl Rng {
    /// A stream from a seed.
    pub fn new(seed: u64) -> Rng {
        Rng(seed)
    }
    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in `[0, 1)`.
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in `[lo, hi)`.
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }
    /// Standard normal (Box-Muller).
    pub fn normal(&mut self) -> f64 {
        let u = 1.0 - self.uniform();
        let v = self.uniform();
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

/// What kind of scene to draw.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SceneParams {
    /// Standard deviation of the identity weights (1 = the model's own spread).
    pub spread: f64,
    /// Largest head turn, degrees.
    pub max_turn_deg: f64,
    /// Focal length range, pixels.
    pub focal_px: (f64, f64),
    /// Baseline range, cm.
    pub baseline_cm: (f64, f64),
    /// Range of the pixel noise's standard deviation.
    pub noise_px: (f64, f64),
    /// Which side the profile shows.
    pub side: ProfileSide,
    /// Shape outside the modes' span: the standard deviation (cm) of a few
    /// smooth bumps along the surface normal (0: none, the person is in the
    /// span). See [`off_span_bumps`].
    pub off_span_cm: f64,
}

impl Default for SceneParams {
    /// The realistic cases of the accuracy tests.
    fn default() -> Self {
        SceneParams {
            spread: 1.5,
            max_turn_deg: 8.0,
            focal_px: (1500.0, 3500.0),
            baseline_cm: (60.0, 150.0),
            noise_px: (0.0, 2.0),
            side: ProfileSide::Right,
            off_span_cm: 0.0,
        }
    }
}

/// A synthetic person in front of a rig, and what the rig saw.
#[derive(Clone, Debug)]
pub struct Scene {
    /// The person's true vertices in the rig frame (cm).
    pub truth_in_rig: Vec<Point3<f64>>,
    /// The person's vertices in the model frame.
    pub truth_in_model: Vec<Point3<f64>>,
    /// The true head pose, model frame to rig frame.
    pub rig_from_model: Affine,
    /// The marks the views hold.
    pub views: Views,
    /// The pixel noise used.
    pub noise_px: f64,
}

/// The model frame (x to the subject's left, y up, z out of the face) to
/// the rig frame (y down, the face looking at the frontal camera, i.e. -z).
pub fn rig_from_model_axes() -> Matrix3<f64> {
    Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0))
}

/// A person: weights `N(0, spread^2)` on every mode, then (for
/// `off_span_cm > 0`) the shape no mode holds ([`off_span_bumps`]).
fn random_person(data: &IctData, rng: &mut Rng, spread: f64, off_span_cm: f64) -> Vec<Point3<f64>> {
    let weights: Vec<f64> = (0..data.mode_count)
        .map(|_| spread * rng.normal())
        .collect();
    let mut person = data.person(&weights);
    if off_span_cm > 0.0 {
        off_span_bumps(&mut person, &data.neutral.triangles, off_span_cm, rng);
    }
    person
}

/// Draws a scene.
pub fn random_scene(data: &IctData, rng: &mut Rng, params: &SceneParams) -> Scene {
    let truth_in_model = random_person(data, rng, params.spread, params.off_span_cm);
    let focal = rng.range(params.focal_px.0, params.focal_px.1);
    let b = rng.range(params.baseline_cm.0, params.baseline_cm.1);
    let axis = Unit::new_normalize(Vector3::new(rng.normal(), rng.normal(), rng.normal()));
    let turn = Rotation3::from_axis_angle(&axis, rng.range(0.0, params.max_turn_deg).to_radians());
    let offset = Vector3::new(
        rng.range(-2.0, 2.0),
        rng.range(-2.0, 2.0),
        rng.range(-2.0, 2.0),
    );
    // A baseline in front of the frontal camera and of either profile camera.
    let rig_from_model = Affine {
        linear: turn.into_inner() * rig_from_model_axes(),
        offset: Vector3::new(b, 0.0, b) + offset,
    };
    let truth_in_rig: Vec<_> = truth_in_model
        .iter()
        .map(|p| rig_from_model.apply(p))
        .collect();
    let rig = Rig::orthogonal_pair(focal, b, [1000.0, 1500.0], [1000.0, 1500.0], params.side);
    let noise_px = rng.range(params.noise_px.0, params.noise_px.1);
    let mut noisy = |p: Point2<f64>| p + Vector2::new(rng.normal(), rng.normal()) * noise_px;
    let mut front = BTreeMap::new();
    let mut profile = BTreeMap::new();
    for f in data.features.iter().map(|f| &f.feature) {
        let p = truth_in_rig[f.vertex as usize];
        if f.visible(View::Front, params.side)
            && let Some(px) = rig.front.project(&p)
        {
            front.insert(f.name.clone(), noisy(px));
        }
        if f.visible(View::Profile, params.side)
            && let Some(px) = rig.profile.project(&p)
        {
            profile.insert(f.name.clone(), noisy(px));
        }
    }
    Scene {
        truth_in_rig,
        truth_in_model,
        rig_from_model,
        views: Views {
            rig,
            front,
            profile,
            landmarks: Default::default(),
            point_sd: Default::default(),
        },
        noise_px,
    }
}

/// What kind of phone photos to take (see [`phone_scene`]).
#[derive(Clone, Debug, PartialEq)]
pub struct PhoneParams {
    /// Standard deviation of the identity weights.
    pub spread: f64,
    /// Shape outside the modes' span, as [`SceneParams::off_span_cm`].
    pub off_span_cm: f64,
    /// Image width and height (a 12 MP portrait photo: 3024 x 4032).
    pub size_px: [u32; 2],
    /// Lenses to draw from, mm equivalent on a 35 mm frame (diagonal 43.27 mm).
    pub lenses_mm: Vec<f64>,
    /// The head's height (top to chin) as a fraction of the frame's height.
    pub fill: (f64, f64),
    /// Angle of the side photo from the front one, degrees.
    pub side_deg: (f64, f64),
    /// Largest tilt and roll of either camera, degrees.
    pub tilt_deg: f64,
    /// Largest aim offset (the head not centred), degrees.
    pub aim_deg: f64,
    /// Range of the marking noise's standard deviation, pixels.
    pub noise_px: (f64, f64),
    /// Which side the profile shows.
    pub side: ProfileSide,
}

impl Default for PhoneParams {
    /// Phone photos as most users take them.
    fn default() -> Self {
        PhoneParams {
            spread: 1.0,
            off_span_cm: 0.0,
            size_px: [3024, 4032],
            lenses_mm: vec![26.0, 52.0, 77.0],
            fill: (0.35, 0.70),
            side_deg: (60.0, 120.0),
            tilt_deg: 5.0,
            aim_deg: 4.0,
            noise_px: (1.0, 4.0),
            side: ProfileSide::Right,
        }
    }
}

impl PhoneParams {
    /// Photos of `size_px` whose frame holds the whole head, the side one
    /// 80 to 100 degrees round on `side`: what automatic points are tested
    /// on (nearer than 35 % of the frame a portrait's side view cuts the
    /// face, and a face seen from far round the side shows no midline).
    pub fn whole_head(size_px: [u32; 2], side: ProfileSide) -> PhoneParams {
        PhoneParams {
            size_px,
            side_deg: (80.0, 100.0),
            fill: (0.35, 0.5),
            side,
            ..PhoneParams::default()
        }
    }
}

/// A synthetic person photographed by two phone cameras.
#[derive(Clone, Debug)]
pub struct PhoneScene {
    /// The person's true vertices, model frame (cm).
    pub truth_in_model: Vec<Point3<f64>>,
    /// The same in the frontal camera's frame (cm).
    pub truth_in_rig: Vec<Point3<f64>>,
    /// The true head pose, model frame to the frontal camera's.
    pub rig_from_model: Affine,
    /// The true cameras (frontal camera's frame, cm) and the marks.
    pub views: Views,
    /// Image sizes.
    pub size_px: [u32; 2],
    /// The lenses used, mm equivalent.
    pub lenses_mm: [f64; 2],
    /// The angle between the photos, degrees.
    pub side_deg: f64,
    /// The marking noise used, pixels.
    pub noise_px: f64,
}

/// Draws a person and two phone photos of them: a frontal one and one from
/// the side at an angle in `side_deg`, each with its own lens, distance,
/// tilt, roll and aim, and noisy marks of the features each sees inside
/// its frame (where the surface faces the camera).
pub fn phone_scene(data: &IctData, rng: &mut Rng, params: &PhoneParams) -> PhoneScene {
    let truth_in_model = random_person(data, rng, params.spread, params.off_span_cm);
    let [w, h] = params.size_px.map(|v| v as f64);
    let node = |name: &str| {
        data.features
            .iter()
            .find(|f| f.feature.name == name)
            .map(|f| truth_in_model[f.feature.vertex as usize])
    };
    let height = match (node("head_top"), node("chin")) {
        (Some(a), Some(b)) => (a - b).norm(),
        _ => 23.0,
    };
    let pick = |rng: &mut Rng| {
        let k = ((rng.uniform() * params.lenses_mm.len() as f64) as usize)
            .min(params.lenses_mm.len().saturating_sub(1));
        params.lenses_mm.get(k).copied().unwrap_or(26.0)
    };
    let lenses_mm = [pick(rng), pick(rng)];
    let focal = lenses_mm.map(|mm| crate::io::exif::focal_px_of_lens(mm, params.size_px));
    let distance =
        |rng: &mut Rng, f: f64| f * height / (rng.range(params.fill.0, params.fill.1) * h);
    let small = |rng: &mut Rng, deg: f64| rng.range(-deg, deg).to_radians();

    // The head: a small turn of the model's facing rotation, at the centre
    // of the frontal camera's view.
    let d1 = distance(rng, focal[0]);
    let turn = Rotation3::from_euler_angles(small(rng, 5.0), small(rng, 5.0), small(rng, 3.0));
    let rig_from_model = Affine {
        linear: turn.into_inner() * rig_from_model_axes(),
        offset: Vector3::new(0.0, 0.0, d1),
    };
    let centre = Point3::new(0.0, 0.0, d1);
    let camera = |rng: &mut Rng, towards: Vector3<f64>, distance: f64| {
        // Tilt the direction from the head up or down, roll the camera,
        // aim it off the head's centre.
        let tilt = small(rng, params.tilt_deg);
        let horizontal = Vector3::new(towards.x, 0.0, towards.z).normalize();
        let dir = horizontal * tilt.cos() + Vector3::new(0.0, tilt.sin(), 0.0);
        let at = centre + dir * distance;
        let forward = -dir;
        let down = (Vector3::y() - forward * forward.dot(&Vector3::y())).normalize();
        let right = down.cross(&forward);
        let roll = small(rng, params.tilt_deg);
        let aim =
            Rotation3::from_axis_angle(&Unit::new_normalize(down), small(rng, params.aim_deg))
                * Rotation3::from_axis_angle(
                    &Unit::new_normalize(right),
                    small(rng, params.aim_deg),
                )
                * Rotation3::from_axis_angle(&Unit::new_normalize(forward), roll);
        crate::camera::camera_from_axes(aim * right, aim * down, aim * forward, at)
    };
    let side_deg = rng.range(params.side_deg.0, params.side_deg.1);
    let t = side_deg.to_radians();
    let sideways = match params.side {
        ProfileSide::Right => -t.sin(),
        ProfileSide::Left => t.sin(),
    };
    let front_pose = camera(rng, -Vector3::z(), d1);
    let d2 = distance(rng, focal[1]);
    let profile_pose = camera(rng, Vector3::new(sideways, 0.0, -t.cos()), d2);
    // The frontal camera's frame is the rig frame.
    let to_front = front_pose;
    let pinhole = |f: f64, pose: nalgebra::Isometry3<f64>| crate::camera::Camera {
        fx: f,
        fy: f,
        cx: w / 2.0,
        cy: h / 2.0,
        camera_from_rig: pose * to_front.inverse(),
    };
    let rig = Rig {
        front: pinhole(focal[0], front_pose),
        profile: pinhole(focal[1], profile_pose),
    };
    let truth_in_rig: Vec<Point3<f64>> = truth_in_model
        .iter()
        .map(|p| to_front * rig_from_model.apply(p))
        .collect();
    let noise_px = rng.range(params.noise_px.0, params.noise_px.1);
    let mut noisy = |p: Point2<f64>| p + Vector2::new(rng.normal(), rng.normal()) * noise_px;
    let inside = |p: &Point2<f64>| p.x >= 0.0 && p.y >= 0.0 && p.x < w && p.y < h;
    // A feature is marked where the camera sees it: from far round the
    // side the face's midline is hidden, from close up the jaw's angles.
    let in_sight = |cam: &crate::camera::Camera, p: &Point3<f64>| {
        !hidden(
            p,
            &cam.centre_in_rig(),
            &truth_in_rig,
            &data.neutral.triangles,
        )
    };
    let mut marks = [BTreeMap::new(), BTreeMap::new()];
    for f in data.features.iter().map(|f| &f.feature) {
        let p = truth_in_rig[f.vertex as usize];
        for (k, sees) in [View::Front, View::Profile]
            .map(|v| f.visible(v, params.side))
            .into_iter()
            .enumerate()
        {
            let cam = if k == 0 { &rig.front } else { &rig.profile };
            if sees
                && in_sight(cam, &p)
                && let Some(px) = cam.project(&p)
                && inside(&px)
            {
                marks[k].insert(f.name.clone(), noisy(px));
            }
        }
    }
    let [front, profile] = marks;
    let rotation = to_front.rotation.to_rotation_matrix().into_inner();
    let rig_from_model = Affine {
        linear: rotation * rig_from_model.linear,
        offset: rotation * rig_from_model.offset + to_front.translation.vector,
    };
    PhoneScene {
        truth_in_model,
        truth_in_rig,
        rig_from_model,
        views: Views {
            rig,
            front,
            profile,
            landmarks: Default::default(),
            point_sd: Default::default(),
        },
        size_px: params.size_px,
        lenses_mm,
        side_deg,
        noise_px,
    }
}

/// Whether the segment from `p` to the camera centre `eye` passes through
/// the mesh further than 1.5 cm from `p`. Nearer, it is the point's own
/// rounded surface: a midline point seen from a little behind the side
/// (the nose tip at 100 degrees) lies just past the silhouette, and a user
/// marks it there.
fn hidden(
    p: &Point3<f64>,
    eye: &Point3<f64>,
    positions: &[Point3<f64>],
    triangles: &[[u32; 3]],
) -> bool {
    let along = eye - p;
    let length = along.norm();
    let d = along / length;
    triangles.iter().any(|t| {
        let [a, b, c] = t.map(|i| positions[i as usize]);
        // Moller-Trumbore.
        let (e1, e2) = (b - a, c - a);
        let h = d.cross(&e2);
        let det = e1.dot(&h);
        if det.abs() < 1e-12 {
            return false;
        }
        let s = p - a;
        let u = s.dot(&h) / det;
        if !(0.0..=1.0).contains(&u) {
            return false;
        }
        let q = s.cross(&e1);
        let v = d.dot(&q) / det;
        if v < 0.0 || u + v > 1.0 {
            return false;
        }
        let t = e2.dot(&q) / det;
        t > 1.5 && t < length
    })
}

/// Adds shape that no identity mode holds: eight bumps centred on random
/// face vertices (0..=9408), each moving the surface along its normal by
/// `N(0, sd^2)` at its centre and falling off as a Gaussian of 2.5 cm
/// radius, so that the change is smooth and spans about a face part.
pub fn off_span_bumps(
    positions: &mut [Point3<f64>],
    triangles: &[[u32; 3]],
    sd: f64,
    rng: &mut Rng,
) {
    let normals = crate::io::export::vertex_normals(positions, triangles);
    let bumps: Vec<(Point3<f64>, f64)> = (0..8)
        .map(|_| {
            let v = (rng.uniform() * 9409.0) as usize;
            (positions[v], sd * rng.normal())
        })
        .collect();
    for (p, n) in positions.iter_mut().zip(&normals) {
        let h: f64 = bumps
            .iter()
            .map(|(c, a)| a * (-(*p - c).norm_squared() / (2.0 * 2.5 * 2.5)).exp())
            .sum();
        *p += n * h;
    }
}

/// The face parts of the ICT head, by feature name.
pub fn ict_part_specs() -> Vec<PartSpec> {
    let spec = |name: &str, features: &[&str]| PartSpec {
        name: name.into(),
        features: features.iter().map(|s| s.to_string()).collect(),
    };
    vec![
        spec("brow_r", &["brow_r_outer", "brow_r_mid", "brow_r_inner"]),
        spec("brow_l", &["brow_l_outer", "brow_l_mid", "brow_l_inner"]),
        spec(
            "eye_r",
            &["eye_r_outer", "eye_r_upper", "eye_r_inner", "eye_r_lower"],
        ),
        spec(
            "eye_l",
            &["eye_l_outer", "eye_l_upper", "eye_l_inner", "eye_l_lower"],
        ),
        spec(
            "nose",
            &[
                "nasion",
                "nose_tip",
                "subnasale",
                "nose_r_alar",
                "nose_l_alar",
            ],
        ),
        spec("mouth", &["lip_upper", "lip_lower", "mouth_r", "mouth_l"]),
        spec("jaw", &["chin", "jaw_r_mid", "jaw_l_mid"]),
        spec(
            "cheeks",
            &["cheek_r", "cheek_l", "jaw_r_angle", "jaw_l_angle"],
        ),
        spec("cranium", &["glabella", "head_top", "head_back"]),
    ]
}

/// The ICT neutral head as a model, with [`ict_part_specs`] laid out by `layout`.
pub fn ict_model(data: &IctData, layout: Layout) -> Result<Model, ModelError> {
    let features = data.model_features();
    let parts = layout_parts(&data.neutral, &features, &ict_part_specs(), layout);
    Model::new(data.neutral.clone(), features, parts)
}

/// The ICT neutral head as a model with the first `modes` identity modes:
/// the shipped head's identity prior.
pub fn ict_model_with_modes(
    data: &IctData,
    layout: Layout,
    modes: usize,
) -> Result<Model, ModelError> {
    let all = data.modes()?;
    ict_model(data, layout)?.with_modes(all.truncated(modes))
}

/// How many identity modes the shipped head keeps: measured in
/// docs/accuracy.md (fewer cost accuracy, more cost time and gain nothing).
pub const SHIPPED_MODES: usize = 75;

/// The layout measured best on synthetic people (the ICT head is in cm).
pub const DEFAULT_LAYOUT: Layout = DEFAULT_LAYOUT_IN_CM;

pub use crate::layout::DEFAULT_LAYOUT_IN_CM;

/// Mean distance (rig units) from the given vertices of `adapted` to the
/// true surface `truth` (same triangles).
pub fn mean_surface_distance(
    index: &crate::surface::SurfaceIndex,
    adapted: &[Point3<f64>],
    vertices: std::ops::Range<usize>,
) -> f64 {
    let n = vertices.len().max(1) as f64;
    vertices.map(|v| index.distance(&adapted[v])).sum::<f64>() / n
}

/// The shape error of `adapted` once the best similarity (over `vertices`)
/// has put it onto `truth`: the mean surface distance of those vertices
/// (`index` is `truth`'s surface), and the size of `adapted` over the
/// truth's (1 = the right size).
pub fn similarity_error(
    truth: &[Point3<f64>],
    index: &crate::surface::SurfaceIndex,
    adapted: &[Point3<f64>],
    vertices: std::ops::Range<usize>,
) -> (f64, f64) {
    let (a, t) = (&adapted[vertices.clone()], &truth[vertices.clone()]);
    let Ok((r, s, offset)) = crate::rigid::similarity_closed_form(a, t, &vec![1.0; a.len()]) else {
        return (f64::INFINITY, f64::NAN);
    };
    let moved: Vec<Point3<f64>> = adapted
        .iter()
        .map(|p| Point3::from(r * p.coords * s + offset))
        .collect();
    (mean_surface_distance(index, &moved, vertices), 1.0 / s)
}
