//! The rendered synthetic people that `landmarks` and `heads` measure on:
//! a person from the identity model, two phone photos of them (the frontal
//! head turned up to 15 degrees more), varied skin, light, background and
//! photo size; with `FACEADAPT_HAIR=1`, hair 0.5 to 3 cm thick on their
//! scalp. `FACEADAPT_NOISE=<sigma>` adds a phone's grain to both
//! photos: Gaussian noise of that many grey levels a channel, then JPEG at
//! quality 85 (with either, `landmarks` prints its table and leaves the
//! shipped one as it is).
use face_core::camera::{Camera, ProfileSide};
use face_core::io::ict::IctData;
use face_core::synthetic::photo::{Hair, Look, render_with_hair};
use face_core::synthetic::{PhoneParams, PhoneScene, Rng, phone_scene};
use image::RgbImage;
use nalgebra::{Point3, Unit, UnitQuaternion, Vector3};

/// Photo sizes drawn from (width, height).
const SIZES: [[u32; 2]; 3] = [[1200, 1600], [2000, 3000], [3024, 4032]];
/// Skin tones drawn from, fully lit (light to very dark).
const SKINS: [[f64; 3]; 5] = [
    [232.0, 196.0, 170.0],
    [222.0, 180.0, 155.0],
    [198.0, 134.0, 100.0],
    [141.0, 85.0, 54.0],
    [90.0, 56.0, 37.0],
];

/// The first seed; person `k` is seed `FIRST_SEED + k`.
pub const FIRST_SEED: u64 = 9000;

/// One person and their two photos.
pub struct Person {
    pub scene: PhoneScene,
    pub side: ProfileSide,
    /// The person's vertices as the frontal photo shows them (turned).
    pub turned: Vec<Point3<f64>>,
    /// The angle between the two photos' views of the head (degrees): the
    /// cameras' angle with the frontal head's turn.
    pub views_deg: f64,
    pub front_photo: RgbImage,
    pub profile_photo: RgbImage,
}

impl Person {
    /// The frontal and the profile camera.
    pub fn cameras(&self) -> [Camera; 2] {
        [self.scene.views.rig.front, self.scene.views.rig.profile]
    }
}

/// Person `k` (seed `FIRST_SEED + k`): right profiles for even `k`, left
/// for odd.
pub fn person(data: &IctData, k: u64) -> Person {
    let mut rng = Rng::new(FIRST_SEED + k);
    let size = SIZES[(rng.uniform() * 3.0) as usize % 3];
    let side = if k.is_multiple_of(2) {
        ProfileSide::Right
    } else {
        ProfileSide::Left
    };
    let params = PhoneParams {
        size_px: size,
        side_deg: (75.0, 105.0),
        // The whole head in both photos (at 0.7 a portrait photo's side
        // view cuts the face).
        fill: (0.3, 0.5),
        side,
        ..PhoneParams::default()
    };
    let scene = phone_scene(data, &mut rng, &params);
    let look = Look {
        skin: SKINS[(rng.uniform() * 5.0) as usize % 5],
        light: Vector3::new(rng.range(-0.7, 0.7), rng.range(-0.8, 0.2), -1.0),
        ambient: rng.range(0.2, 0.45),
        background: if rng.uniform() < 0.5 {
            None
        } else {
            Some([0, 0, 0].map(|_| rng.range(20.0, 235.0) as u8))
        },
    };
    // The head turned up to 15 degrees about the front camera's vertical.
    let yaw = rng.range(-15.0, 15.0).to_radians();
    let [front_cam, profile_cam] = [scene.views.rig.front, scene.views.rig.profile];
    let (turned, turn) = turned(&scene.truth_in_rig, &front_cam, yaw);
    let front_rotation = front_cam.camera_from_rig.rotation * turn;
    let views_deg = (profile_cam.camera_from_rig.rotation * front_rotation.inverse())
        .angle()
        .to_degrees();
    let triangles = &data.neutral.triangles;
    let hair = hairy()
        .then(|| hair(data, &scene.truth_in_model, &mut rng))
        .flatten();
    let render = |camera: &Camera, positions: &[Point3<f64>]| {
        render_with_hair(camera, positions, triangles, size, &look, hair.as_ref())
    };
    let mut front_photo = render(&front_cam, &turned);
    let mut profile_photo = render(&profile_cam, &scene.truth_in_rig);
    if let Some(sigma) = grain() {
        let mut r = Rng::new(FIRST_SEED + k + 5000);
        for photo in [&mut front_photo, &mut profile_photo] {
            *photo = grainy(photo, sigma, &mut r);
        }
    }
    Person {
        scene,
        side,
        turned,
        views_deg,
        front_photo,
        profile_photo,
    }
}

/// Hair colours drawn from (sRGB): black, dark brown, auburn, blond, grey.
const HAIRS: [[f64; 3]; 5] = [
    [30.0, 26.0, 24.0],
    [70.0, 48.0, 34.0],
    [120.0, 60.0, 35.0],
    [200.0, 170.0, 110.0],
    [170.0, 170.0, 165.0],
];

/// Whether `FACEADAPT_HAIR` asks for hair on the people (set, and
/// neither empty nor `0`).
pub fn hairy() -> bool {
    std::env::var("FACEADAPT_HAIR").is_ok_and(|v| !v.is_empty() && v != "0")
}

/// Hair 0.5 to 3 cm thick on the scalp of a person (`model`: their
/// vertices in the model frame).
fn hair(data: &IctData, model: &[Point3<f64>], rng: &mut Rng) -> Option<Hair> {
    let thickness = rng.range(0.5, 3.0);
    let colour = HAIRS[(rng.uniform() * 5.0) as usize % 5];
    Hair::on_scalp(data, model, thickness, colour)
}

/// The grain `FACEADAPT_NOISE` asks for (grey levels), if any; a value that
/// is not a number stops the run.
pub fn grain() -> Option<f64> {
    let v = std::env::var("FACEADAPT_NOISE").ok()?;
    match v.parse::<f64>() {
        Ok(sigma) if sigma >= 0.0 => Some(sigma),
        _ => {
            eprintln!("FACEADAPT_NOISE={v}: not a number of grey levels");
            std::process::exit(2)
        }
    }
}

/// `photo` with Gaussian noise of `sigma` grey levels a channel, through a
/// JPEG of quality 85, as a phone in dim light gives it.
fn grainy(photo: &RgbImage, sigma: f64, rng: &mut Rng) -> RgbImage {
    let mut noisy = photo.clone();
    for c in noisy.iter_mut() {
        *c = (f64::from(*c) + sigma * rng.normal())
            .round()
            .clamp(0.0, 255.0) as u8;
    }
    let mut jpeg = Vec::new();
    let encoded =
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, 85).encode_image(&noisy);
    match encoded
        .ok()
        .and_then(|()| image::load_from_memory(&jpeg).ok())
    {
        Some(decoded) => decoded.to_rgb8(),
        None => noisy,
    }
}

/// `points` turned by `yaw` about the camera's vertical through their
/// centre, and that turn.
fn turned(
    points: &[Point3<f64>],
    camera: &Camera,
    yaw: f64,
) -> (Vec<Point3<f64>>, UnitQuaternion<f64>) {
    let c = points.iter().fold(Vector3::zeros(), |s, p| s + p.coords) / points.len() as f64;
    let down = camera.camera_from_rig.rotation.inverse() * Vector3::y();
    let r = UnitQuaternion::from_axis_angle(&Unit::new_normalize(down), yaw);
    let turned = points
        .iter()
        .map(|p| Point3::from(c + r * (p.coords - c)))
        .collect();
    (turned, r)
}
