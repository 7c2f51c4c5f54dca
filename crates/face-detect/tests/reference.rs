//! The tract route against Google's own TFLite interpreter: the committed
//! outputs of `scripts/mediapipe_reference.py` (LiteRT) on two committed
//! inputs.
use std::path::Path;

use face_detect::network;

fn reference(name: &str) -> Vec<f32> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/reference")
        .join(name);
    let bytes = std::fs::read(&path).expect("reference output");
    bytes
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect()
}

fn input(name: &str, scale: f32, offset: f32) -> Vec<f32> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/reference")
        .join(name);
    let img = image::open(path).expect("reference input").to_rgb8();
    img.pixels()
        .flat_map(|p| p.0.map(|c| f32::from(c) * scale + offset))
        .collect()
}

/// The largest difference, over the largest magnitude.
fn relative_error(ours: &[f32], theirs: &[f32]) -> f32 {
    assert_eq!(ours.len(), theirs.len());
    let scale = theirs.iter().fold(0f32, |m, v| m.max(v.abs()));
    ours.iter()
        .zip(theirs)
        .fold(0f32, |m, (a, b)| m.max((a - b).abs()))
        / scale
}

#[test]
fn the_detector_gives_the_reference_interpreters_outputs() {
    let out = network::detector()
        .unwrap()
        .run(input("detector_input.png", 1.0 / 127.5, -1.0))
        .unwrap();
    let regressors = relative_error(&out[0], &reference("detector_regressors.f32"));
    let scores = relative_error(&out[1], &reference("detector_scores.f32"));
    assert!(regressors < 1e-4 && scores < 1e-4, "{regressors} {scores}");
}

#[test]
fn the_landmarks_give_the_reference_interpreters_outputs() {
    let out = network::landmarks()
        .unwrap()
        .run(input("landmark_input.png", 1.0 / 255.0, 0.0))
        .unwrap();
    let theirs = reference("landmark_output.f32");
    let points = relative_error(&out[0], &theirs[..1404]);
    // 468 points within 1/100 pixel of a 192-pixel crop.
    let worst_px = out[0]
        .iter()
        .zip(&theirs[..1404])
        .fold(0f32, |m, (a, b)| m.max((a - b).abs()));
    assert!(points < 1e-4 && worst_px < 0.01, "{points} {worst_px}");
    assert!((out[1][0] - theirs[1404]).abs() < 1e-3);
}
