//! faceadapt's feature points from MediaPipe's landmarks: each feature is
//! a weighted mean of a few landmarks moved by a fixed offset in the
//! face's own frame, by the table
//! `mapping.json`, which `cargo run -p xtask -- landmarks` measures on
//! rendered synthetic people whose feature pixels are known. The table also
//! holds each feature's measured error, which becomes its confidence.
use std::collections::BTreeMap;
use std::sync::OnceLock;

use nalgebra::{Point2, Vector2};
use serde::{Deserialize, Serialize};

use face_core::adapt::VertexMark;

use crate::face::Face;

/// The measured table.
#[derive(Clone, Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Mapping {
    /// `faceadapt-landmarks/2`.
    pub format: String,
    /// How it was measured (people, photos, command).
    pub measured_on: String,
    /// One entry per feature of the frontal photo.
    pub features: Vec<FeatureMap>,
    /// The profile's features, as `profile` places them: their measured
    /// errors, in eye spans.
    pub profile: Vec<Measured>,
    /// The other landmarks, each tied to a vertex of the shipped head.
    #[serde(default)]
    pub ties: Vec<Tie>,
    /// The profile's ear, tied to a vertex of the shipped head.
    #[serde(default)]
    pub ear: Option<EarTie>,
    /// Each landmark's mirror twin (the landmark at the same place on the
    /// face's other side; its own on the midline): the second landmark run
    /// averages a mirrored crop's with the direct one's by it. Empty: no
    /// mirrored run.
    #[serde(default)]
    pub mirror: Vec<usize>,
}

/// The ear that a profile shows ([`crate::ear`]), tied to the shipped
/// head's vertex it lands nearest to (the smallest median distance on the
/// people that choose), one per side, with its measured error (eye spans).
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct EarTie {
    /// The vertex for a right profile (the subject's right ear).
    pub right: u32,
    /// The vertex for a left profile.
    pub left: u32,
    /// Median distance from the vertex on the held-out photos.
    pub median: f64,
    /// 95th-percentile distance on the held-out photos.
    pub p95: f64,
}

/// A landmark tied to the shipped head's vertex it lands nearest to, with
/// its measured error (eye spans): a point that the identity prior fits
/// beside the features.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Tie {
    /// The landmark (index into MediaPipe's 468).
    pub landmark: usize,
    /// The vertex of the shipped head.
    pub vertex: u32,
    /// Median distance from the vertex on the held-out photos.
    pub median: f64,
    /// 95th-percentile distance on the held-out photos.
    pub p95: f64,
}

/// A feature's measured error, eye spans.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Measured {
    /// The vocabulary's name.
    pub name: String,
    /// Median error on the held-out photos.
    pub median: f64,
    /// 95th-percentile error on the held-out photos.
    pub p95: f64,
    /// What is added to where the profile's outline puts the feature: the
    /// median of the true point less the found one on the photos that
    /// choose, in eye spans, x towards the face's front and y down (zero
    /// where it did not make those photos' median error smaller, and for
    /// the features only laid out). Profile features only.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub offset: [f64; 2],
}

fn is_zero(offset: &[f64; 2]) -> bool {
    *offset == [0.0; 2]
}

/// One feature: a weighted mean of landmarks and an offset in eye spans
/// (the distance between the outer eye corners) along the face's axes (x
/// from the image-left eye to the image-right eye, y down the face).
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FeatureMap {
    /// The vocabulary's name.
    pub name: String,
    /// The landmarks (indices into MediaPipe's 468) and their weights,
    /// heaviest first: positive and summing to 1, so their blend lies
    /// among them.
    pub blend: Blend,
    /// The offset from the landmarks' weighted mean, eye spans.
    pub offset: [f64; 2],
    /// Median error on the held-out photos, eye spans.
    pub median: f64,
    /// 95th-percentile error on the held-out photos, eye spans.
    pub p95: f64,
}

/// Landmarks (indices into MediaPipe's 468) and their weights.
pub type Blend = Vec<(usize, f64)>;

/// The shipped table.
pub fn mapping() -> &'static Mapping {
    static MAPPING: OnceLock<Mapping> = OnceLock::new();
    MAPPING.get_or_init(|| serde_json::from_str(include_str!("mapping.json")).unwrap_or_default())
}

/// A feature point found in a photo.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Found {
    /// Photo pixels.
    #[serde(serialize_with = "pixel")]
    pub at: Point2<f64>,
    /// The error expected of it, photo pixels (its measured median).
    pub expected_error_px: f64,
    /// 0..1: the face's presence times how reliably the feature is placed
    /// (`exp(-p95 / 0.05)`, p95 in eye spans: 0.37 for a feature whose
    /// 95th-percentile error is a twentieth of the eye span).
    pub confidence: f64,
}

impl Found {
    /// Its per-axis standard deviation, pixels: its expected error as the
    /// median of a 2D Gaussian, at least half a pixel.
    pub fn sd_px(&self) -> f64 {
        (self.expected_error_px / MEDIAN_OVER_SD).max(0.5)
    }
}

fn pixel<S: serde::Serializer>(p: &Point2<f64>, s: S) -> Result<S::Ok, S::Error> {
    let round = |c: f64| (c * 10.0).round() / 10.0;
    [round(p.x), round(p.y)].serialize(s)
}

/// A feature whose measured 95th-percentile error exceeds this (eye spans)
/// is not placed automatically: a point that far off misleads the fit more
/// than a missing one (the head's top in the frontal photo, which the
/// landmarks do not reach; the profile's laid-out brows, cheeks and jaw).
pub const MAX_P95: f64 = 0.15;

/// The confidence of a feature of 95th-percentile error `p95` (eye spans)
/// on a face of presence `presence`.
pub fn confidence(presence: f64, p95: f64) -> f64 {
    presence * (-p95 / 0.05).exp()
}

/// The features `face` gives by `mapping`.
pub fn front_points(face: &Face, mapping: &Mapping) -> BTreeMap<String, Found> {
    let (x, y) = face.axes();
    let span = face.eye_span();
    mapping
        .features
        .iter()
        .filter(|f| {
            f.p95 <= MAX_P95
                && !f.blend.is_empty()
                && f.blend.iter().all(|&(k, _)| k < face.landmarks.len())
        })
        .map(|f| {
            let mean = f
                .blend
                .iter()
                .fold(Vector2::zeros(), |s, &(k, w)| s + face.at(k).coords * w);
            let at = Point2::from(mean) + (x * f.offset[0] + y * f.offset[1]) * span;
            let found = Found {
                at,
                expected_error_px: f.median * span,
                confidence: confidence(face.presence, f.p95),
            };
            (f.name.clone(), found)
        })
        .collect()
}

/// The median distance of a 2D Gaussian's points from its centre over its
/// per-axis standard deviation (`sqrt(2 ln 2)`).
const MEDIAN_OVER_SD: f64 = 1.1774;

/// The landmarks of `face` tied to the shipped head's vertices by
/// `mapping`, each with its measured per-axis deviation in pixels.
pub fn front_landmarks(face: &Face, mapping: &Mapping) -> Vec<VertexMark> {
    let span = face.eye_span();
    mapping
        .ties
        .iter()
        .filter(|t| t.landmark < face.landmarks.len() && t.p95 <= MAX_P95)
        .map(|t| tied(t.vertex, face.at(t.landmark), t.median, span))
        .collect()
}

/// A point found at `px` and tied to `vertex` by a measurement whose median
/// error was `median` eye spans, in a photo whose eye span is `span`
/// pixels: its per-axis deviation is that median's, in pixels.
pub(crate) fn tied(vertex: u32, px: Point2<f64>, median: f64, span: f64) -> VertexMark {
    VertexMark {
        vertex,
        px,
        sd_px: median / MEDIAN_OVER_SD * span,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_table_reads_and_names_distinct_features() {
        let m: Mapping = serde_json::from_str(include_str!("mapping.json")).unwrap();
        assert_eq!(m.format, "faceadapt-landmarks/2");
        let mut names: Vec<_> = m.features.iter().map(|f| &f.name).collect();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), m.features.len());
        for f in &m.features {
            assert!(f.p95 >= f.median, "{}", f.name);
            assert!(
                f.blend.iter().all(|&(k, w)| k < 468 && w > 0.0),
                "{}",
                f.name
            );
            let total: f64 = f.blend.iter().map(|b| b.1).sum();
            assert!(
                (total - 1.0).abs() < 1e-9,
                "{}: weights sum to {total}",
                f.name
            );
        }
    }

    #[test]
    fn the_landmarks_mirror_twins_pair_off_the_eye_corners_with_each_other() {
        let m = mapping();
        assert_eq!(m.mirror.len(), 468);
        for (k, &twin) in m.mirror.iter().enumerate() {
            assert_eq!(m.mirror[twin], k, "{k}'s twin {twin}");
        }
        let [right, left] = crate::face::EYE_OUTER;
        assert_eq!(m.mirror[right], left);
        // The mesh's midline (nose, lips, chin, forehead): a few dozen.
        let midline = (0..468).filter(|&k| m.mirror[k] == k).count();
        assert!((10..60).contains(&midline), "{midline} on the midline");
    }
}
