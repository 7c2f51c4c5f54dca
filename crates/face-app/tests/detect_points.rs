//! A new photo gets its points found automatically (face_detect, on the
//! photo's loading thread), and a view that has the user's points keeps them.
#![allow(clippy::unwrap_used, clippy::expect_used)]
mod common;

use std::path::{Path, PathBuf};

use common::{app_with, drag, root, scratch, settle};
use egui::vec2;
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use face_app::FaceApp;
use face_app::app::Command;
use face_app::document::Mark;
use face_core::camera::{ProfileSide, View};

fn app_detecting(open: Vec<PathBuf>, dir: &Path) -> Harness<'static, FaceApp> {
    app_with(open, dir, vec2(1280.0, 800.0), true)
}

/// The phone example's two photos, opened with their points found.
fn phone_photos_found(dir: &Path) -> Harness<'static, FaceApp> {
    let photos = root().join("assets/examples/phone-1");
    app_detecting(
        vec![photos.join("front.jpg"), photos.join("profile.jpg")],
        dir,
    )
}

#[test]
fn two_new_photos_get_their_points_found() {
    let dir = scratch("detect-photos");
    let mut h = phone_photos_found(&dir);
    let doc = &h.state().history.doc;
    let [front, profile] = [&doc.marks[0], &doc.marks[1]];
    assert!(front.len() >= 28, "{} front points", front.len());
    assert!(profile.len() >= 6, "{} profile points", profile.len());
    assert!(front.contains_key("nose_tip") && profile.contains_key("nose_tip"));
    assert!(
        doc.landmarks[0].len() > 400,
        "{} landmarks",
        doc.landmarks[0].len()
    );
    // The profile's ear, tied to its vertex.
    assert_eq!(doc.landmarks[1].len(), 1, "the profile's ear");
    // They are saved with the project and read back.
    let saved = face_app::project::views_file_json(doc, &dir.join("p.json"));
    let back = face_core::io::views::parse_views(&saved, &dir.join("p.json")).unwrap();
    assert_eq!(back.landmarks, doc.landmarks);
    // So are the found points' own deviations, each point's.
    let sd = doc.point_sd(View::Front);
    assert_eq!(sd.len(), front.len());
    assert_eq!(back.point_sd[0], sd);
    let said: Vec<&str> = h.state().messages.iter().map(|m| m.text.as_str()).collect();
    assert!(
        said.iter().any(|m| m.contains("points automatically")),
        "{said:?}"
    );
    // The profile's points not found are said to be the user's, and how.
    assert!(
        said.iter()
            .any(|m| m.contains("profile points")
                && m.contains("others are yours: \"Place missing\"")),
        "{said:?}"
    );
    // The adaptation runs on them: a head, and the next anchor is none.
    assert!(h.state().next_anchor(View::Front).is_none());
    assert!(h.state().adaptation().is_some());
    assert_eq!(h.state().own_marks(View::Front), 0);
    let front_count = doc.marks[0].len();
    // A found point dragged is the user's: finding again asks first.
    let at = h.state().mark_on_screen(View::Front, "chin").unwrap();
    drag(&mut h, at, vec2(0.0, 12.0));
    assert_eq!(h.state().own_marks(View::Front), 1);
    // The dragged point is where the user put it, with no deviation of
    // the detection's.
    let sd = h.state().history.doc.point_sd(View::Front);
    assert!(!sd.contains_key("chin") && sd.len() == front_count - 1);
    h.get_all_by_label("Find points").next().unwrap().click();
    h.run_steps(2);
    settle(&mut h);
    assert!(h.state().ui.replace.is_some(), "no question asked");
}

#[test]
fn a_views_file_s_own_points_are_kept() {
    let dir = scratch("detect-keeps");
    let views = root().join("assets/examples/person-1/views.json");
    let theirs = face_core::io::views::read_views(&views).unwrap();
    let h = app_detecting(vec![views], &dir);
    let doc = &h.state().history.doc;
    assert_eq!(doc.marks[0].len(), theirs.points[0].len());
    for (name, p) in &theirs.points[0] {
        let face_app::document::Mark::At(at) = doc.marks[0][name] else {
            panic!("{name} hidden");
        };
        assert!((at - p).norm() < 1e-9, "{name} moved");
    }
}

#[test]
fn a_mirrored_profile_is_found_as_the_left_side_and_undo_takes_it_all_back() {
    let dir = scratch("detect-left");
    let photos = root().join("assets/examples/phone-1");
    let profile = image::open(photos.join("profile.jpg")).unwrap().fliph();
    let mirrored = dir.join("profile-left.png");
    profile.save(&mirrored).unwrap();
    let mut h = app_detecting(vec![photos.join("front.jpg"), mirrored], &dir);
    let app = h.state();
    assert_eq!(app.history.doc.camera.side, ProfileSide::Left);
    assert!(app.history.doc.marks[1].contains_key("nose_tip"));
    let said: Vec<&str> = app.messages.iter().map(|m| m.text.as_str()).collect();
    assert!(said.iter().any(|m| m.contains("left side")), "{said:?}");
    // The photo, its side and its points are one undo step (the photos
    // arrive in either order).
    for _ in 0..2 {
        if h.state().history.doc.photos[1].is_some() {
            h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
            h.run_steps(2);
        }
    }
    let doc = &h.state().history.doc;
    assert!(
        doc.photos[1].is_none() && doc.marks[1].is_empty(),
        "{:?} {:?}",
        doc.photos,
        doc.marks[1].keys()
    );
    assert_eq!(doc.camera.side, ProfileSide::Right);
}

#[test]
fn a_photo_without_a_face_says_so_and_leaves_the_anchors_to_click() {
    let dir = scratch("detect-none");
    let blank = dir.join("wall.png");
    image::RgbImage::from_pixel(640, 480, image::Rgb([180, 170, 160]))
        .save(&blank)
        .unwrap();
    let h = app_detecting(vec![blank], &dir);
    let app = h.state();
    assert!(app.history.doc.photos[0].is_some());
    assert!(app.history.doc.marks[0].is_empty());
    let said: Vec<&str> = app.messages.iter().map(|m| m.text.as_str()).collect();
    assert!(
        said.iter().any(|m| m.contains("No front points found")),
        "{said:?}"
    );
    assert!(app.next_anchor(View::Front).is_some());
}

#[test]
fn finding_points_again_asks_before_replacing_the_users_own() {
    let dir = scratch("detect-again");
    let views = root().join("assets/examples/phone-1/views.json");
    let theirs = face_core::io::views::read_views(&views).unwrap();
    let mut h = app_detecting(vec![views], &dir);
    let front = |h: &Harness<'_, FaceApp>| h.state().history.doc.placed(View::Front);
    assert_eq!(front(&h), theirs.points[0]);
    let find_again = |h: &mut Harness<'_, FaceApp>| {
        h.get_all_by_label("Find points").next().unwrap().click();
        h.run_steps(2);
        settle(h);
    };
    // "Keep mine" keeps them.
    find_again(&mut h);
    let said: Vec<&str> = h.state().messages.iter().map(|m| m.text.as_str()).collect();
    assert!(
        h.state().ui.replace.is_some(),
        "no question asked: {said:?}"
    );
    h.get_by_label("Keep mine").click();
    h.run_steps(2);
    assert!(h.state().ui.replace.is_none());
    assert_eq!(front(&h), theirs.points[0]);
    // A click beside the question (meant for the photo) leaves it asked;
    // Escape keeps them.
    find_again(&mut h);
    let beside = h.state().ui.photos[0].rect.left_top() + egui::vec2(20.0, 20.0);
    h.hover_at(beside);
    h.step();
    h.drag_at(beside);
    h.step();
    h.drop_at(beside);
    h.run_steps(2);
    assert!(h.state().ui.replace.is_some(), "a click beside it answered");
    h.key_press(egui::Key::Escape);
    h.run_steps(2);
    assert!(h.state().ui.replace.is_none());
    assert_eq!(front(&h), theirs.points[0]);
    // "Replace" puts the points found, one undo step.
    find_again(&mut h);
    h.get_by_label("Replace").click();
    h.run_steps(2);
    let found = h.state().ui.found[0].clone();
    assert!(found.len() >= 28, "{} found", found.len());
    for (name, f) in &found {
        assert_eq!(front(&h)[name], f.at, "{name}");
        assert!(f.confidence > 0.0 && f.confidence <= 1.0);
    }
    assert_eq!(
        h.state().own_marks(View::Front),
        front(&h).len() - found.len()
    );
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    h.run_steps(2);
    assert_eq!(front(&h), theirs.points[0]);
}

#[test]
fn a_new_photo_s_points_replace_the_found_ones_and_ask_before_the_users_own() {
    let dir = scratch("detect-new-photo");
    let photos = root().join("assets/examples/phone-1");
    // Found points follow a new photo of the view, in one undo step.
    let mut h = app_detecting(vec![photos.join("front.jpg")], &dir);
    let first = h.state().history.doc.marks[0].clone();
    assert!(first.len() >= 28 && h.state().own_marks(View::Front) == 0);
    // Found points: the steps ask to check them, not to click anchors.
    assert!(h.query_by_label_contains("check its points").is_some());
    assert!(h.query_by_label_contains("click its anchors").is_none());
    let flipped = dir.join("front-flipped.png");
    image::open(photos.join("front.jpg"))
        .unwrap()
        .fliph()
        .save(&flipped)
        .unwrap();
    let ctx = h.ctx.clone();
    h.state_mut()
        .run(&ctx, Command::OpenPhoto(View::Front, flipped.clone()));
    settle(&mut h);
    let second = h.state().history.doc.marks[0].clone();
    assert!(h.state().ui.replace.is_none(), "asked over found points");
    assert_ne!(second, first, "the old photo's points stayed");
    assert_eq!(h.state().own_marks(View::Front), 0);
    // An undo brings the first photo back with what was found in it (its
    // points are not taken for the user's own), a redo the second.
    h.state_mut().run(&ctx, Command::Undo);
    h.run_steps(2);
    assert_eq!(h.state().history.doc.marks[0], first);
    assert_eq!(h.state().own_marks(View::Front), 0);
    assert_eq!(h.state().ui.found[0].len(), first.len());
    h.state_mut().run(&ctx, Command::Redo);
    h.run_steps(2);
    assert_eq!(h.state().history.doc.marks[0], second);
    assert_eq!(h.state().own_marks(View::Front), 0);
    // One point of the user's: asked; Keep mine keeps it, and the rest come
    // from the new photo.
    let at = h.state().mark_on_screen(View::Front, "chin").unwrap();
    drag(&mut h, at, vec2(0.0, 12.0));
    let chin = h.state().history.doc.marks[0]["chin"];
    h.state_mut().run(
        &ctx,
        Command::OpenPhoto(View::Front, photos.join("front.jpg")),
    );
    settle(&mut h);
    assert!(h.state().ui.replace.is_some(), "no question asked");
    h.state_mut().run(&ctx, Command::ReplaceFound(false));
    let third = &h.state().history.doc.marks[0];
    assert_eq!(third["chin"], chin, "the user's point moved");
    assert_eq!(
        third["nose_tip"], first["nose_tip"],
        "the rest stayed the old photo's"
    );
    assert_eq!(h.state().own_marks(View::Front), 1);
    // A photo opened before, opened again after a new person: its points
    // are found again (its picture was kept, not its points).
    h.state_mut().run(&ctx, Command::New);
    h.state_mut()
        .run(&ctx, Command::Close(face_app::app::CloseChoice::Discard));
    assert!(h.state().history.doc.marks[0].is_empty());
    h.state_mut().run(
        &ctx,
        Command::OpenPhoto(View::Front, photos.join("front.jpg")),
    );
    settle(&mut h);
    assert_eq!(h.state().history.doc.marks[0].len(), first.len());
    // A view of hand-placed points: asked first, and kept where the user says so.
    let views = root().join("assets/examples/person-1/views.json");
    let mut h = app_detecting(vec![views], &dir);
    let theirs = h.state().history.doc.marks[0].clone();
    let ctx = h.ctx.clone();
    h.state_mut().run(
        &ctx,
        Command::OpenPhoto(View::Front, photos.join("front.jpg")),
    );
    settle(&mut h);
    assert!(h.state().ui.replace.is_some(), "no question asked");
    assert_eq!(h.state().history.doc.marks[0], theirs);
    h.state_mut().run(&ctx, Command::ReplaceFound(true));
    assert_ne!(h.state().history.doc.marks[0], theirs);
    assert_eq!(h.state().own_marks(View::Front), 0);
}

#[test]
fn a_found_point_the_user_moves_is_followed_however_far() {
    let dir = scratch("detect-move-found");
    let mut h = phone_photos_found(&dir);
    assert!(h.state().history.doc.landmarks[0].len() > 400);
    // Down by about 4 % of the eye span (38 px of this photo), a
    // correction of the detector's size, then to four and eight times that
    // in all.
    // (Image pixels, as the view is framed.)
    for (by, least) in [(38.0, 30.0), (115.0, 140.0), (153.0, 290.0)] {
        let at = h.state().mark_on_screen(View::Front, "chin").unwrap();
        let (_, scale) = h.state().ui.photos[0].mapping.unwrap();
        drag(&mut h, at, vec2(0.0, by * scale));
        h.run_steps(3);
        let moved = {
            let doc = &h.state().history.doc;
            let Mark::At(now) = doc.marks[0]["chin"] else {
                panic!("the chin is hidden")
            };
            (now - doc.found_sd[0]["chin"].0).norm()
        };
        assert!(moved > least, "moved {moved} px");
        let residual = h.state().derived.residual_px[0]["chin"];
        // Before the landmarks near it gave way: the whole 38 px, and the
        // point ringed as misplaced; before the user's points were exempt
        // from the robust losses, 16 px of 38 and 135 of 153.
        assert!(
            !h.state().derived.suspect.contains("chin") && residual < 8.0,
            "the head stayed {residual:.1} px from the chin moved {moved:.1} px"
        );
    }
}

#[test]
fn the_profile_s_ear_is_dragged_like_a_point_and_moves_the_angle() {
    let dir = scratch("detect-ear");
    let mut h = phone_photos_found(&dir);
    let angle = |h: &Harness<'_, FaceApp>| match &h.state().derived.estimate {
        Some(Ok(e)) => e.angle_deg,
        other => panic!("no estimate: {other:?}"),
    };
    let found = h.state().history.doc.landmarks[1][0].px;
    let before = angle(&h);
    // Back by 150 image pixels (about 6 mm on this photo's face).
    let at = h.state().ui.photos[1].to_screen(found).unwrap();
    let (_, scale) = h.state().ui.photos[1].mapping.unwrap();
    drag(&mut h, at, vec2(-150.0 * scale, 0.0));
    settle(&mut h);
    let moved = h.state().history.doc.landmarks[1][0].px;
    assert!(
        (moved - found - nalgebra::Vector2::new(-150.0, 0.0)).norm() < 5.0,
        "the ear at {moved}, found at {found}"
    );
    let after = angle(&h);
    assert!(
        (after - before).abs() > 0.5,
        "{before:.1} -> {after:.1} degrees"
    );
    // The drag is one undo step.
    let ctx = h.ctx.clone();
    h.state_mut().run(&ctx, Command::Undo);
    settle(&mut h);
    assert_eq!(h.state().history.doc.landmarks[1][0].px, found);
}
