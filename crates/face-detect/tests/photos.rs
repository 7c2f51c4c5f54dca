//! Detection on photos whose truth is known: rendered synthetic people
//! (feature pixels exact), the public-domain astronaut portrait (checked by
//! eye once, kept as a small expectation), and photos that must fail
//! clearly. Tests that need `../shared` skip without it.
use std::path::PathBuf;

use face_core::camera::{ProfileSide, View};
use face_core::io::ict::{IctData, locate};
use face_core::io::output::shipped_head;
use face_core::model::Model;
use face_core::synthetic::photo::{Hair, Look, render_with, render_with_hair};
use face_core::synthetic::{PhoneParams, PhoneScene, Rng, phone_scene};
use face_detect::FaceError;
use image::{Rgb, RgbImage, imageops};
use nalgebra::Point2;

fn astronaut() -> Option<RgbImage> {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/photos/astronaut.png");
    match image::open(&path) {
        Ok(img) => Some(img.to_rgb8()),
        Err(_) => {
            eprintln!("skipped: {} not found", path.display());
            None
        }
    }
}

/// The synthetic people's head model, or `None` (said) without ../shared.
fn ict() -> Option<IctData> {
    let Some(dir) = locate() else {
        eprintln!("skipped: ICT-FaceKit data not found");
        return None;
    };
    Some(IctData::load(&dir).expect("ICT-FaceKit data"))
}

/// A photo of the phone example (assets, always there), shrunk to 756 x
/// 1008.
fn phone_example(name: &str) -> RgbImage {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../assets/examples/phone-1")
        .join(name);
    let photo = image::open(&path).expect("the example photo").to_rgb8();
    imageops::resize(&photo, 756, 1008, imageops::FilterType::Triangle)
}

/// Person `seed` photographed whole-headed at 1500 x 2000: their right
/// profile for an even seed, their left for an odd one.
fn person(data: &IctData, seed: u64) -> (ProfileSide, PhoneParams, PhoneScene) {
    let side = if seed.is_multiple_of(2) {
        ProfileSide::Right
    } else {
        ProfileSide::Left
    };
    let params = PhoneParams::whole_head([1500, 2000], side);
    let scene = phone_scene(data, &mut Rng::new(seed), &params);
    (side, params, scene)
}

/// Person `seed`'s right profile (whole-headed, 1500 x 2000) on a keyed
/// green background ([`keyed`]), to be replaced by a wall.
fn keyed_profile(data: &IctData, seed: u64) -> (PhoneScene, RgbImage) {
    let params = PhoneParams::whole_head([1500, 2000], ProfileSide::Right);
    let scene = phone_scene(data, &mut Rng::new(seed), &params);
    let look = Look {
        background: Some([0, 255, 0]),
        ..Look::default()
    };
    let tris = &data.neutral.triangles;
    let camera = &scene.views.rig.profile;
    let photo = render_with(camera, &scene.truth_in_rig, tris, params.size_px, &look);
    (scene, photo)
}

/// Whether a pixel of [`keyed_profile`] is its background.
fn keyed(p: &Rgb<u8>) -> bool {
    p.0[1] > 200 && p.0[0] < 60 && p.0[2] < 60
}

/// The profile points that `photo`, taken with a lens of `focal_px`, shows
/// of the shipped head's `model`, its side found.
fn profile_points(photo: RgbImage, model: &Model, focal_px: f64) -> face_detect::ProfilePoints {
    face_detect::profile(photo, model, &model.mesh.positions, focal_px, None, true)
        .expect("the profile's points")
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

#[test]
fn the_astronauts_eyes_nose_and_mouth_are_found_on_them() {
    let Some(img) = astronaut() else { return };
    let found = face_detect::front(img).unwrap();
    // Pixels read off the photo by eye (512 x 512; the eye span is 62 px).
    let expected = [
        ("eye_r_outer", [194.0, 101.0]),
        ("eye_l_outer", [256.0, 104.0]),
        ("eye_r_inner", [212.0, 104.0]),
        ("eye_l_inner", [238.0, 104.0]),
        ("nose_tip", [223.0, 126.0]),
        ("mouth_r", [201.0, 143.0]),
        ("mouth_l", [246.0, 146.0]),
    ];
    for (name, [x, y]) in expected {
        let p = found.points[name].at;
        let miss = (p - Point2::new(x, y)).norm();
        assert!(
            miss < 6.0,
            "{name} at {p}, {miss:.1} px from the eye's {x}, {y}"
        );
    }
    assert!(found.warnings.is_empty(), "{:?}", found.warnings);
}

#[test]
fn synthetic_people_get_their_points_within_the_measured_errors() {
    let Some(data) = ict() else { return };
    let head = shipped_head().unwrap();
    let model = &head.model;
    let (mut front_err, mut profile_err, mut landmark_err) = (Vec::new(), Vec::new(), Vec::new());
    let mut ear_err = Vec::new();
    // People outside the ones the table was measured on (seeds 9000..9047).
    for seed in 9100..9103u64 {
        let (side, params, scene) = person(&data, seed);
        let rig = scene.views.rig;
        let span = |cam: &face_core::camera::Camera| {
            let at = |n: &str| {
                let f = model.features.iter().find(|f| f.name == n).unwrap();
                scene.truth_in_rig[f.vertex as usize]
            };
            let (a, b) = (at("eye_r_outer"), at("eye_l_outer"));
            let depth = cam.point_in_camera(&nalgebra::center(&a, &b)).z;
            cam.fx * (b - a).norm() / depth
        };
        let look = Look::default();
        let tris = &data.neutral.triangles;
        let photo = render_with(&rig.front, &scene.truth_in_rig, tris, params.size_px, &look);
        let front = face_detect::front(photo).unwrap();
        let eyes = span(&rig.front);
        for (name, p) in &front.points {
            let f = model.features.iter().find(|f| &f.name == name).unwrap();
            let t = rig
                .front
                .project(&scene.truth_in_rig[f.vertex as usize])
                .unwrap();
            front_err.push((p.at - t).norm() / eyes);
        }
        // The landmarks, each against its tied vertex.
        assert!(
            front.landmarks.len() > 400,
            "{} landmarks",
            front.landmarks.len()
        );
        for l in &front.landmarks {
            let t = rig
                .front
                .project(&scene.truth_in_rig[l.vertex as usize])
                .unwrap();
            landmark_err.push((l.px - t).norm() / eyes);
        }
        let photo = render_with(
            &rig.profile,
            &scene.truth_in_rig,
            tris,
            params.size_px,
            &look,
        );
        let found = profile_points(photo, model, rig.profile.fx);
        assert_eq!(found.side, side, "seed {seed}: the side the nose points to");
        let eyes = span(&rig.profile);
        // The ear, against the vertex it is tied to.
        let tie = face_detect::features::mapping().ear.clone().unwrap();
        let vertex = if side == ProfileSide::Right {
            tie.right
        } else {
            tie.left
        };
        let ear = found.ear.expect("an ear on a bald synthetic head");
        let t = rig
            .profile
            .project(&scene.truth_in_rig[vertex as usize])
            .unwrap();
        ear_err.push((ear.at - t).norm() / eyes);
        // The lips are placed only where they are measured reliable
        // (mapping.json's p95 under face_detect's limit): not today.
        for name in ["nose_tip", "subnasale", "chin", "lip_upper", "lip_lower"] {
            let f = model.features.iter().find(|f| f.name == name).unwrap();
            let t = rig
                .profile
                .project(&scene.truth_in_rig[f.vertex as usize])
                .unwrap();
            let Some(p) = found.points.get(name) else {
                assert!(name.starts_with("lip_"), "seed {seed}: no {name}");
                continue;
            };
            profile_err.push((p.at - t).norm() / eyes);
        }
        assert!(
            front.points.len() >= 30
                && model
                    .features
                    .iter()
                    .filter(|f| f.visible(View::Front, side))
                    .count()
                    >= front.points.len()
        );
    }
    // The measured medians (docs/accuracy.md) are 1.5 to 4.4 % frontal and
    // 1.2 to 2.2 % for the profile's nose tip, subnasale and chin.
    // The landmarks' measured median is 2.1 %.
    // The ear's measured median is 4.5 %.
    let (f, p, l) = (median(front_err), median(profile_err), median(landmark_err));
    let e = median(ear_err);
    assert!(
        f < 0.04 && p < 0.05 && l < 0.04 && e < 0.08,
        "median errors: frontal {f:.3}, profile {p:.3}, landmarks {l:.3}, ear {e:.3} eye spans"
    );
}

#[test]
fn a_photo_without_a_face_says_so() {
    let grey = RgbImage::from_pixel(800, 600, Rgb([128, 128, 128]));
    assert!(matches!(face_detect::front(grey), Err(FaceError::NoFace)));
}

#[test]
fn a_photo_turned_a_quarter_without_its_orientation_is_found_and_said() {
    let Some(img) = astronaut() else { return };
    let turned = imageops::rotate90(&img);
    let found = face_detect::front(turned).unwrap();
    assert!(
        found.warnings.iter().any(|w| w.contains("needs turning")),
        "{:?}",
        found.warnings
    );
    // The eyes are found where the turn put them: x' = h - y.
    let p = found.points["eye_r_outer"].at;
    assert!((p - Point2::new(512.0 - 101.0, 194.0)).norm() < 8.0, "{p}");
}

#[test]
fn of_two_faces_the_larger_is_taken_and_the_other_said() {
    let Some(img) = astronaut() else { return };
    // The head and shoulders, and the same smaller beside them.
    let face = imageops::crop_imm(&img, 110, 10, 230, 250).to_image();
    let small = imageops::resize(&face, 184, 200, imageops::FilterType::Triangle);
    let mut both = RgbImage::from_pixel(430, 250, Rgb([200, 200, 200]));
    imageops::replace(&mut both, &face, 0, 0);
    imageops::replace(&mut both, &small, 240, 30);
    let found = face_detect::front(both).unwrap();
    assert!(
        found.points["nose_tip"].at.x < 230.0,
        "the larger face: {:?}",
        found.points["nose_tip"]
    );
    assert!(
        found.warnings.iter().any(|w| w.contains("other face")),
        "{:?}",
        found.warnings
    );
}

#[test]
fn a_tiny_face_or_a_cut_one_is_refused_or_said_never_a_panic() {
    let Some(img) = astronaut() else { return };
    let tiny = imageops::resize(&img, 96, 96, imageops::FilterType::Triangle);
    let mut big = RgbImage::from_pixel(3000, 2000, Rgb([90, 90, 90]));
    imageops::replace(&mut big, &tiny, 1400, 900);
    match face_detect::front(big) {
        Err(FaceError::NoFace | FaceError::TooSmall { .. }) => {}
        other => panic!("a 12-pixel face: {other:?}"),
    }
    // The face's right half outside the photo.
    let cut = imageops::crop_imm(&img, 0, 0, 232, 512).to_image();
    match face_detect::front(cut) {
        Ok(found) => assert!(
            found.warnings.iter().any(|w| w.contains("cut by")),
            "{:?}",
            found.warnings
        ),
        Err(e) => assert!(!e.to_string().is_empty()),
    }
}

#[test]
fn a_profile_photo_without_a_person_says_so() {
    let head = shipped_head().unwrap();
    let m = &head.model;
    let grey = RgbImage::from_pixel(800, 1000, Rgb([128, 128, 128]));
    let e = face_detect::profile(grey, m, &m.mesh.positions, 1000.0, None, true).unwrap_err();
    assert!(e.to_string().contains("no head found"), "{e}");
}

#[test]
fn a_photo_seen_in_a_mirror_gives_the_same_landmarks_mirrored() {
    // The landmarks are found on the crop and on its mirror image, each
    // averaged with its twin's: the photo's mirror image then gives the
    // same face, which one network run alone does not (it is not
    // symmetric).
    let photo = phone_example("front.jpg");
    let w = f64::from(photo.width());
    let pyramid = |p: &RgbImage| face_detect::sampling::Pyramid::new(p.clone());
    let direct = face_detect::face::find_face(&pyramid(&photo)).unwrap();
    let mirrored =
        face_detect::face::find_face(&pyramid(&imageops::flip_horizontal(&photo))).unwrap();
    let twin = &face_detect::features::mapping().mirror;
    let span = direct.eye_span();
    let misses: Vec<f64> = (0..468)
        .map(|k| {
            let m = mirrored.at(twin[k]);
            (direct.at(k) - Point2::new(w - m.x, m.y)).norm() / span
        })
        .collect();
    let (mid, worst) = (
        median(misses.clone()),
        misses.iter().cloned().fold(0.0, f64::max),
    );
    eprintln!(
        "mirror: median {:.2} %, worst {:.2} % of the eye span",
        100.0 * mid,
        100.0 * worst
    );
    assert!(mid < 0.007 && worst < 0.03, "median {mid}, worst {worst}");
}

#[test]
fn a_profile_in_front_of_a_room_s_things_is_refused_and_a_frame_on_the_wall_is_not() {
    let Some(data) = ict() else { return };
    let head = shipped_head().unwrap();
    let model = &head.model;
    for seed in 9100..9104u64 {
        let (scene, photo) = keyed_profile(&data, seed);
        let rig = scene.views.rig;
        // The keyed background replaced by a grey wall with `blocks` on it
        // (x, y, width, height, colour; the last one drawn on top).
        let on_wall = |blocks: &[([u32; 4], [u8; 3])]| {
            let mut out = photo.clone();
            for (x, y, p) in out.enumerate_pixels_mut() {
                if keyed(p) {
                    let inside =
                        |b: &[u32; 4]| x >= b[0] && x < b[0] + b[2] && y >= b[1] && y < b[1] + b[3];
                    p.0 = blocks
                        .iter()
                        .rev()
                        .find(|(b, _)| inside(b))
                        .map_or([120, 120, 120], |(_, c)| *c);
                }
            }
            out
        };
        let found = |photo: RgbImage| {
            face_detect::profile(
                photo,
                model,
                &model.mesh.positions,
                rig.profile.fx,
                None,
                true,
            )
        };
        // A room's things: 60 blocks of random colours, 20 to 320 px.
        let mut r = Rng::new(seed + 77);
        let room: Vec<([u32; 4], [u8; 3])> = (0..60)
            .map(|_| {
                let mut u = |scale: f64| (r.uniform() * scale) as u32;
                let b = [u(1500.0), u(2000.0), 20 + u(300.0), 20 + u(300.0)];
                (b, [u(255.0), u(255.0), u(255.0)].map(|v| v as u8))
            })
            .collect();
        match found(on_wall(&room)) {
            Err(e @ face_detect::ProfileError::Cluttered { .. }) => {
                assert!(e.to_string().contains("plain wall"), "{e}")
            }
            other => panic!("person {seed} in front of a room: {other:?}"),
        }
        // One frame on the wall, clear of the head: the points are found.
        let frame = [([60, 300, 250, 300], [90, 60, 40])];
        let found = found(on_wall(&frame)).unwrap();
        let t = rig
            .profile
            .project(
                &scene.truth_in_rig[model
                    .features
                    .iter()
                    .find(|f| f.name == "nose_tip")
                    .unwrap()
                    .vertex as usize],
            )
            .unwrap();
        let miss = (found.points["nose_tip"].at - t).norm() / found.eye_span_px;
        assert!(
            miss < 0.1,
            "person {seed}: the nose tip {miss:.2} eye spans off"
        );
    }
}

#[test]
fn hair_is_not_taken_for_the_ear_and_leaves_the_profile_s_points_in_place() {
    let Some(data) = ict() else { return };
    let head = shipped_head().unwrap();
    let model = &head.model;
    let vertex = |name: &str| {
        model
            .features
            .iter()
            .find(|f| f.name == name)
            .unwrap()
            .vertex
    };
    let tie = face_detect::features::mapping().ear.clone().unwrap();
    // Hair 2.5 cm thick down to the nape, light on dark skin and dark on
    // light: the strands shade it in steps, as an ear's folds do.
    let (brown, dark) = ([141.0, 85.0, 54.0], [90.0, 56.0, 37.0]);
    let (grey, blond, black) = (
        [170.0, 170.0, 165.0],
        [200.0, 170.0, 110.0],
        [30.0, 26.0, 24.0],
    );
    let light = Look::default().skin;
    let looks = [
        (brown, grey),
        (dark, blond),
        (light, black),
        (brown, blond),
        (dark, grey),
        (light, [70.0, 48.0, 34.0]),
    ];
    let mut ears = 0;
    for (k, seed) in (9100..9106u64).enumerate() {
        let (side, params, scene) = person(&data, seed);
        let rig = scene.views.rig;
        let (skin, colour) = looks[k];
        let hair = Hair::on_scalp(&data, &scene.truth_in_model, 2.5, colour).unwrap();
        let photo = render_with_hair(
            &rig.profile,
            &scene.truth_in_rig,
            &data.neutral.triangles,
            params.size_px,
            &Look {
                skin,
                ..Look::default()
            },
            Some(&hair),
        );
        let found = profile_points(photo, model, rig.profile.fx);
        let off = |v: u32, at: Point2<f64>| {
            let t = rig
                .profile
                .project(&scene.truth_in_rig[v as usize])
                .unwrap();
            (at - t).norm() / found.eye_span_px
        };
        // The hair's lower edge at the back of the head is a step, not a
        // nose (taken for one by how far it stands out alone: 9104's nose
        // tip was put there, 2.4 eye spans off).
        assert_eq!(found.side, side, "seed {seed}: the side the nose points to");
        for (name, bound) in [("nose_tip", 0.05), ("chin", 0.1)] {
            let miss = off(vertex(name), found.points[name].at);
            assert!(miss < bound, "seed {seed}: {name} {miss:.3} eye spans off");
        }
        // An ear that turns the layout is the ear, not the hair (without
        // the skin's colour to tell them apart, 9101's was on its blond
        // hair, 0.57 eye spans off).
        for l in &found.landmarks {
            let v = if side == ProfileSide::Right {
                tie.right
            } else {
                tie.left
            };
            assert_eq!(l.vertex, v);
            let miss = off(v, l.px);
            assert!(miss < 0.2, "seed {seed}: the ear {miss:.2} eye spans off");
            ears += 1;
        }
    }
    // The hair stops at the ear's top: the ear stands out still.
    assert!(ears >= 4, "an ear on {ears} of 6");
}

#[test]
fn the_side_photo_given_as_the_front_one_is_refused_as_the_wrong_way_round() {
    // The detector takes the side view for a face; the landmark network
    // says it sees none there (face presence 0.02 to 0.06; 1.00 on the front).
    let side = phone_example("profile.jpg");
    match face_detect::front(side) {
        Err(e @ FaceError::NotFacing { .. }) => {
            assert!(e.to_string().contains("wrong way round"), "{e}")
        }
        other => panic!(
            "the side photo as the front: {:?}",
            other.map(|f| f.face.presence)
        ),
    }
}

#[test]
fn a_frontal_photo_given_as_the_side_one_is_refused() {
    // The landmark network follows a frontal face surely (presence 1.00 on
    // the phone example and the astronaut; at most 0.76 on the 144 rendered
    // side views, with hair and grain or without), and the outline of a
    // face seen from the front is no profile: its 8 points had lain on the
    // cheek and the ear.
    let head = shipped_head().unwrap();
    let m = &head.model;
    let mut photos = vec![("the phone example's front", phone_example("front.jpg"))];
    photos.extend(astronaut().map(|a| ("the astronaut", a)));
    for (what, photo) in photos {
        match face_detect::profile(photo, m, &m.mesh.positions, 1000.0, None, true) {
            Err(e @ face_detect::ProfileError::Frontal { presence, turn_deg }) => {
                assert!(presence >= face_detect::FRONTAL_PRESENCE, "{what}: {e}");
                assert!(turn_deg < 15.0, "{what}: {e}");
                assert!(
                    e.to_string().contains("shows the face from the front"),
                    "{e}"
                );
            }
            other => panic!(
                "{what} as the side photo: {:?}",
                other.map(|p| p.points.len())
            ),
        }
    }
    // The phone example's side photo is not refused.
    assert!(
        face_detect::profile(
            phone_example("profile.jpg"),
            m,
            &m.mesh.positions,
            1200.0,
            None,
            true
        )
        .is_ok()
    );
}

#[test]
fn a_side_photo_is_refused_as_frontal_only_while_the_face_turns_less_than_35_degrees() {
    let Some(data) = ict() else { return };
    let head = shipped_head().unwrap();
    let m = &head.model;
    for seed in 9200..9204u64 {
        for deg in [10.0, 20.0, 50.0, 90.0] {
            let mut params = PhoneParams::whole_head([1500, 2000], ProfileSide::Right);
            params.side_deg = (deg, deg);
            let scene = phone_scene(&data, &mut Rng::new(seed), &params);
            let camera = &scene.views.rig.profile;
            let tris = &data.neutral.triangles;
            let photo = render_with(
                camera,
                &scene.truth_in_rig,
                tris,
                params.size_px,
                &Look::default(),
            );
            let found = face_detect::profile(photo, m, &m.mesh.positions, camera.fx, None, true);
            match found {
                Err(face_detect::ProfileError::Frontal { turn_deg, .. }) => {
                    assert!(deg < 35.0, "seed {seed}, {deg} degrees round: refused");
                    assert!(
                        (turn_deg - deg).abs() < 8.0,
                        "seed {seed}: {turn_deg:.0} for {deg}"
                    );
                }
                // Not refused as frontal (at 50 degrees the outline may
                // still find no nose: its own refusal).
                other => assert!(
                    deg > 35.0 && (deg < 90.0 || other.is_ok()),
                    "seed {seed}, {deg} degrees round: {:?}",
                    other.map(|p| p.points.len())
                ),
            }
        }
    }
}

#[test]
fn a_shadow_on_the_wall_is_not_taken_for_the_head() {
    // The head's shadow cast on a light wall behind it (the wall 0.6 times
    // as light there): beside the head it had been taken for the person,
    // and the profile refused as cut by the photo's border; overlapping the
    // back of the head, it had widened the head and put the nose tip 0.4
    // to 2.6 eye spans off.
    let Some(data) = ict() else { return };
    let head = shipped_head().unwrap();
    let model = &head.model;
    for seed in 9100..9103u64 {
        let (scene, photo) = keyed_profile(&data, seed);
        let rig = scene.views.rig;
        let xs: Vec<u32> = (photo.enumerate_pixels())
            .filter(|(_, _, p)| !keyed(p))
            .map(|(x, _, _)| x)
            .collect();
        let width = f64::from(xs.iter().max().unwrap() - xs.iter().min().unwrap());
        // The keyed background a wall, darker where the head, moved
        // `behind` of its width back (the face looks to +x) and a little
        // down, hides the light.
        let with_shadow = |behind: Option<f64>| {
            let (dx, dy) = behind.map_or((i64::MAX / 4, 0), |b| {
                ((b * width) as i64, (0.05 * width) as i64)
            });
            let mut out = photo.clone();
            for (x, y, p) in out.enumerate_pixels_mut() {
                if !keyed(photo.get_pixel(x, y)) {
                    continue;
                }
                let (sx, sy) = (i64::from(x) + dx, i64::from(y) - dy);
                let inside = |v: i64, n: u32| (0..i64::from(n)).contains(&v);
                let shaded = inside(sx, photo.width())
                    && inside(sy, photo.height())
                    && !keyed(photo.get_pixel(sx as u32, sy as u32));
                let k = if shaded { 0.6 } else { 1.0 };
                p.0 = [200.0 * k, 200.0 * k, 190.0 * k].map(|c: f64| c as u8);
            }
            out
        };
        let nose = |photo: RgbImage| {
            let found = profile_points(photo, model, rig.profile.fx);
            (found.points["nose_tip"].at, found.eye_span_px)
        };
        let (plain, span) = nose(with_shadow(None));
        for behind in [0.4, 1.2] {
            let moved = (nose(with_shadow(Some(behind))).0 - plain).norm() / span;
            assert!(
                moved < 0.02,
                "seed {seed}, the shadow {behind} head widths behind: the nose tip moved {moved:.2} eye spans"
            );
        }
    }
}
