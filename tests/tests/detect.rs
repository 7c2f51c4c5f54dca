//! `face-cli detect` and `face-cli adapt --front --profile`: a head from
//! two photos with no marks, against the true head where the photos are
//! rendered from one, and photos the detector cannot use.
#![allow(clippy::unwrap_used, clippy::expect_used)]
use std::process::Output;

use face_core::camera::ProfileSide;
use face_core::io::ict::{IctData, locate};
use face_core::io::obj::read_obj;
use face_core::surface::SurfaceIndex;
use face_core::synthetic::photo::{Look, render_with};
use face_core::synthetic::{PhoneParams, Rng, phone_scene, similarity_error};
use faceadapt_tests::{Scratch, assert_refused, root, stderr};

fn phone_photos(s: &Scratch) {
    for f in ["front.jpg", "profile.jpg"] {
        std::fs::copy(root().join("assets/examples/phone-1").join(f), s.join(f)).unwrap();
    }
}

/// `face-cli adapt --front FRONT --profile PROFILE --out OUT`, then `more`.
fn adapt_photos(s: &Scratch, [front, profile]: [&str; 2], out: &str, more: &[&str]) -> Output {
    let mut args = vec![
        "adapt",
        "--front",
        front,
        "--profile",
        profile,
        "--out",
        out,
    ];
    args.extend_from_slice(more);
    s.run(&args)
}

#[test]
fn two_photos_without_marks_make_a_head() {
    let s = Scratch::new("detect-adapt");
    phone_photos(&s);
    let photos = ["front.jpg", "profile.jpg"];
    let o = adapt_photos(&s, photos, "head.glb", &["--report", "report.json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let glb = std::fs::read(s.join("head.glb")).unwrap();
    assert_eq!(&glb[..4], b"glTF");
    assert!(
        stderr(&o).contains("found 31 frontal and"),
        "{}",
        stderr(&o)
    );
}

/// People rendered by two phone cameras, made into heads by `face-cli adapt
/// --front --profile` with nothing else given: shape (mm, after the best
/// similarity) and size against their true heads. Measured on 72 people
/// (docs/accuracy.md, `xtask heads`): shape median 2.0 mm, 95th percentile
/// 2.8 to 3.0 mm; size 2.6 %, from the identity prior alone. These two:
/// 1.76 and 2.14 mm, 4.0 and 6.4 %.
#[test]
fn heads_from_rendered_photos_are_within_the_measured_error_of_the_true_heads() {
    let Some(dir) = locate() else {
        eprintln!("skipped: ../shared/data/ict-facekit not found (set FACEADAPT_ICT_DIR)");
        return;
    };
    let data = IctData::load(&dir).unwrap();
    let s = Scratch::new("detect-truth");
    // People outside the ones the landmark table was measured on.
    for (seed, side) in [(9200, ProfileSide::Right), (9201, ProfileSide::Left)] {
        let params = PhoneParams::whole_head([1500, 2000], side);
        let scene = phone_scene(&data, &mut Rng::new(seed), &params);
        let (rig, tris) = (scene.views.rig, &data.neutral.triangles);
        for (cam, name) in [(rig.front, "front.png"), (rig.profile, "profile.png")] {
            let photo = render_with(
                &cam,
                &scene.truth_in_rig,
                tris,
                params.size_px,
                &Look::default(),
            );
            photo.save(s.join(name)).unwrap();
        }
        let o = adapt_photos(&s, ["front.png", "profile.png"], "head.obj", &[]);
        assert!(o.status.success(), "seed {seed}: {}", stderr(&o));
        // The views' units are cm, as the truth's.
        let head = read_obj(&s.join("head.obj")).unwrap();
        let index = SurfaceIndex::new(&scene.truth_in_model, tris);
        let (e, size) = similarity_error(&scene.truth_in_model, &index, &head.positions, 0..9409);
        eprintln!(
            "seed {seed}: shape {:.2} mm, size error {:.1} %",
            10.0 * e,
            100.0 * (size - 1.0).abs()
        );
        assert!(10.0 * e < 4.2, "seed {seed}: shape {:.2} mm", 10.0 * e);
        // With no length given the size is the identity prior's, known to
        // about 4 % (the estimate's standard deviation): within three.
        assert!((size - 1.0).abs() < 0.12, "seed {seed}: size {size:.3}");
    }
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
    let landmarks = views["front"]["landmarks"].as_array().unwrap();
    assert!(landmarks.len() > 400, "{} landmarks", landmarks.len());
    let o = s.run(&["adapt", "--views", "views.json", "--out", "head.obj"]);
    assert!(o.status.success(), "{}", stderr(&o));
    // Nothing lost on the way through the file: the head that `adapt
    // --front --profile` makes in one step.
    let o = adapt_photos(&s, ["front.jpg", "profile.jpg"], "direct.obj", &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let vertices = |f: &str| -> Vec<String> {
        let text = std::fs::read_to_string(s.join(f)).unwrap();
        text.lines()
            .filter(|l| l.starts_with("v "))
            .map(String::from)
            .collect()
    };
    assert_eq!(vertices("head.obj"), vertices("direct.obj"));
    // Another model: the landmarks, tied to the shipped head, are dropped
    // with a warning.
    let head = root().join("assets/ict-head");
    for f in [
        "head.obj",
        "identity.modes",
        "expressions.modes",
        "head.toml",
    ] {
        std::fs::copy(head.join(f), s.join(f)).unwrap();
    }
    let o = s.run(&[
        "adapt",
        "--views",
        "views.json",
        "--model",
        "head.toml",
        "--out",
        "other.glb",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("landmarks are tied to the shipped head's vertices"),
        "{}",
        stderr(&o)
    );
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
