//! Automatic feature points: finds the face in a frontal photo with
//! MediaPipe's face detector and 468 landmarks (run by tract, pure Rust),
//! maps the landmarks to faceadapt's feature vocabulary by a measured
//! table, and lays out the profile's points on its silhouette.
//!
//! ```no_run
//! let photo = image::open("front.jpg").unwrap().to_rgb8();
//! let front = face_detect::front(photo).unwrap();
//! println!("nose tip at {}", front.points["nose_tip"].at);
//! ```
use std::collections::BTreeMap;

use face_core::adapt::VertexMark;
use face_core::camera::ProfileSide;
use face_core::model::Model;
use image::RgbImage;
use nalgebra::{Point2, Point3};

pub mod detector;
pub mod ear;
pub mod face;
pub mod features;
mod mean_colour;
pub mod network;
pub mod photo;
pub mod profile;
pub mod sampling;
pub mod silhouette;

pub use face::{Face, FaceError};
pub use features::Found;
pub use profile::{ProfileError, ProfilePoints};

/// The frontal photo's points.
#[derive(Clone, Debug)]
pub struct FrontPoints {
    /// The face, with its 468 landmarks.
    pub face: Face,
    /// The vocabulary's features, by name.
    pub points: BTreeMap<String, Found>,
    /// The other landmarks, tied to the shipped head's vertices (those
    /// inside the photo): what the identity prior fits beside the points.
    pub landmarks: Vec<VertexMark>,
    /// What a user should know: other faces, a turned photo, points outside it.
    pub warnings: Vec<String>,
}

/// The features of the largest face in a frontal `photo` (upright: EXIF
/// orientation applied).
pub fn front(photo: RgbImage) -> Result<FrontPoints, FaceError> {
    let pyramid = sampling::Pyramid::new(photo);
    let face = face::find_face(&pyramid)?;
    let mut points = features::front_points(&face, features::mapping());
    let mut warnings = Vec::new();
    if face.others > 0 {
        warnings.push(format!(
            "{} other face(s) found; the largest one was taken",
            face.others
        ));
    }
    let (x, _) = face.axes();
    let roll = x.y.atan2(x.x).to_degrees();
    if face.quarter_turns != 0 || roll.abs() > 45.0 {
        warnings.push(format!(
            "the face lies turned: the photo needs turning by about {:.0} degrees clockwise to be upright (its EXIF orientation is probably lost)",
            if face.quarter_turns != 0 { 90.0 * f64::from(face.quarter_turns) } else { (-roll).rem_euclid(360.0) }
        ));
    }
    let [w, h] = pyramid.size().map(f64::from);
    let inside = |p: &Point2<f64>| p.x >= 0.0 && p.y >= 0.0 && p.x < w && p.y < h;
    let outside: Vec<String> = points
        .iter()
        .filter(|(_, p)| !inside(&p.at))
        .map(|(n, _)| n.clone())
        .collect();
    if !outside.is_empty() {
        warnings.push(format!(
            "the face is cut by the photo's border: {} left out",
            outside.join(", ")
        ));
        points.retain(|n, _| !outside.contains(n));
    }
    let mut landmarks = features::front_landmarks(&face, features::mapping());
    landmarks.retain(|l| inside(&l.px));
    Ok(FrontPoints {
        face,
        points,
        landmarks,
        warnings,
    })
}

/// A face in the profile photo that the landmark network follows this
/// surely, and turned less than [`FRONTAL_TURN_DEG`] from the camera, is
/// seen from the front, and the profile is refused
/// ([`ProfileError::Frontal`]). On the 144 rendered frontal photos (turned
/// up to 15 degrees) the presence was at least 0.99998; on the 144 side
/// views (75 to 105 degrees round) at most 0.76.
pub const FRONTAL_PRESENCE: f64 = 0.99;

/// The landmarks' turn from the camera ([`face::turn_deg`]) below which a
/// face followed surely is seen from the front. Rendered people photographed
/// from 0 to 55 degrees round, ten at each: the turn follows, a little short
/// far round (0: 1 to 5, 20: 15 to 25, 30: 26 to 35, 40: 35 to 42, 50: 41
/// to 46); the outline's nose tip was right (within 0.06 eye spans) from
/// 45 degrees round on, and off by 1.4 to 1.9 eye spans at 30 and mostly at
/// 40 (from 55 degrees on the network no longer follows the face).
pub const FRONTAL_TURN_DEG: f64 = 35.0;

/// The profile points of `model` (its generic head `head`, model frame) in
/// a profile `photo` taken with a lens of `focal_px`; `side` if known;
/// `shipped` where `model` is the shipped head (the ear found then turns
/// the layout: [`profile::profile_points`]). Only the points whose measured
/// 95th-percentile error is within [`features::MAX_P95`] are kept.
pub fn profile(
    photo: RgbImage,
    model: &Model,
    head: &[Point3<f64>],
    focal_px: f64,
    side: Option<ProfileSide>,
    shipped: bool,
) -> Result<ProfilePoints, ProfileError> {
    let pyramid = sampling::Pyramid::new(photo);
    if let Some(f) = face::frontal_face(&pyramid)?
        && f.presence >= FRONTAL_PRESENCE
        && f.turn_deg < FRONTAL_TURN_DEG
    {
        return Err(ProfileError::Frontal {
            presence: f.presence,
            turn_deg: f.turn_deg,
        });
    }
    let mut found = profile::profile_points(&pyramid, model, head, focal_px, side, shipped)?;
    let reliable = |name: &String| {
        let measured = features::mapping().profile.iter().find(|m| &m.name == name);
        measured.is_none_or(|m| m.p95 <= features::MAX_P95)
    };
    found.points.retain(|name, _| reliable(name));
    Ok(found)
}
