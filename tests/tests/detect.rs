//! `face-cli detect` and `face-cli adapt --front --profile`: a head from
//! two photos with no marks, and photos the detector cannot use.
#![allow(clippy::unwrap_used, clippy::expect_used)]
use faceadapt_tests::{Scratch, assert_refused, root, stderr};

fn phone_photos(s: &Scratch) {
    for f in ["front.jpg", "profile.jpg"] {
        std::fs::copy(root().join("assets/examples/phone-1").join(f), s.join(f)).unwrap();
    }
}

#[test]
fn two_photos_without_marks_make_a_head() {
    let s = Scratch::new("detect-adapt");
    phone_photos(&s);
    let o = s.run(&[
        "adapt",
        "--front",
        "front.jpg",
        "--profile",
        "profile.jpg",
        "--out",
        "head.glb",
        "--report",
        "report.json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let glb = std::fs::read(s.join("head.glb")).unwrap();
    assert_eq!(&glb[..4], b"glTF");
    assert!(
        stderr(&o).contains("found 31 frontal and"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn detect_writes_a_views_file_that_adapt_reads_and_a_report_of_confidences() {
    let s = Scratch::new("detect-views");
    phone_photos(&s);
    let o = s.run(&[
        "detect",
        "--front",
        "front.jpg",
        "--profile",
        "profile.jpg",
        "--out",
        "views.json",
        "--report",
        "found.json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let views: serde_json::Value =
        serde_json::from_slice(&std::fs::read(s.join("views.json")).unwrap()).unwrap();
    assert_eq!(views["camera"]["model"], "estimate");
    assert_eq!(
        views["front"]["image"], "front.jpg",
        "named relative to the views file"
    );
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(s.join("found.json")).unwrap()).unwrap();
    let nose = &report["front"]["points"]["nose_tip"];
    assert!(
        nose["confidence"].as_f64().unwrap() > 0.0
            && nose["expected_error_px"].as_f64().unwrap() > 0.0
    );
    let o = s.run(&["adapt", "--views", "views.json", "--out", "head.glb"]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn a_photo_without_a_face_is_refused_naming_it() {
    let s = Scratch::new("detect-noface");
    phone_photos(&s);
    let grey = image::RgbImage::from_pixel(600, 800, image::Rgb([128, 128, 128]));
    grey.save(s.join("wall.png")).unwrap();
    let o = s.run(&[
        "detect",
        "--front",
        "wall.png",
        "--profile",
        "profile.jpg",
        "--out",
        "v.json",
    ]);
    assert_refused(&o, "wall.png: no face found");
    assert!(!s.join("v.json").exists());
    let o = s.run(&[
        "detect",
        "--front",
        "front.jpg",
        "--profile",
        "wall.png",
        "--out",
        "v.json",
    ]);
    assert_refused(&o, "wall.png: no head found against the background");
    let o = s.run(&[
        "detect",
        "--front",
        "front.jpg",
        "--profile",
        "front.jpg",
        "--out",
        "front.jpg",
    ]);
    assert!(!o.status.success());
}
