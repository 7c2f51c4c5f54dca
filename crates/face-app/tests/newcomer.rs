//! A new user's path with no file dialog: two photos on the command line,
//! the anchors clicked, a point moved, the head exported to the default
//! path and read back; the typed-path prompt, recovery across sessions,
//! the panels in a small window, and what a photo-less view refuses.
#![allow(clippy::unwrap_used, clippy::expect_used)]
mod common;

use std::collections::BTreeMap;
use std::path::PathBuf;

use common::*;
use egui::vec2;
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use face_app::FaceApp;
use face_app::app::{Command, Pick};
use face_app::document::slot;
use face_app::guide::{Step, step};
use face_app::initial_marks::anchors;
use face_core::camera::View;
use face_core::io::views::read_views;
use nalgebra::Point2;

/// An example's photos.
fn photos(example: &str) -> Vec<PathBuf> {
    ["front.jpg", "profile.jpg"]
        .map(|n| root().join("assets/examples").join(example).join(n))
        .to_vec()
}

/// An example's true marks (the synthetic person's visible features).
fn truth(example: &str) -> [BTreeMap<String, Point2<f64>>; 2] {
    read_views(
        &root()
            .join("assets/examples")
            .join(example)
            .join("views.json"),
    )
    .unwrap()
    .points
}

/// A click at an image pixel of a view.
fn click_image(h: &mut Harness<'_, FaceApp>, view: View, p: Point2<f64>) {
    let at = h.state().ui.photos[slot(view)].to_screen(p).unwrap();
    h.hover_at(at);
    h.step();
    h.drag_at(at);
    h.step();
    h.drop_at(at);
    h.run_steps(2);
}

/// Clicks every anchor of a view at its true place.
fn click_anchors(
    h: &mut Harness<'_, FaceApp>,
    view: View,
    truth: &[BTreeMap<String, Point2<f64>>; 2],
) {
    for (name, _) in anchors(view, face_core::camera::ProfileSide::Right).iter() {
        assert_eq!(h.state().next_anchor(view).map(|a| a.0), Some(*name));
        click_image(h, view, truth[slot(view)][*name]);
    }
    assert!(h.state().next_anchor(view).is_none());
}

#[test]
fn from_two_photos_to_an_exported_head_without_a_dialog() {
    let dir = scratch("newcomer");
    // The user's own copies of the photos: the head is exported beside them.
    let truth = truth("person-1");
    let photos: Vec<PathBuf> = photos("person-1")
        .iter()
        .map(|p| {
            let to = dir.join(p.file_name().unwrap());
            std::fs::copy(p, &to).unwrap();
            to
        })
        .collect();
    let mut h = app_sized(photos, &dir, vec2(1280.0, 800.0));
    assert_eq!(step(h.state()), Step::Anchors);
    for view in [View::Front, View::Profile] {
        click_anchors(&mut h, view, &truth);
    }
    assert_eq!(step(h.state()), Step::Correct, "{:?}", h.state().messages);
    // Move one point (the nose tip) onto its true place.
    let from = h.state().mark_on_screen(View::Front, "nose_tip").unwrap();
    let to = h.state().ui.photos[0]
        .to_screen(truth[0]["nose_tip"])
        .unwrap();
    drag(&mut h, from, to - from);
    let moved = h.state().document().placed(View::Front)["nose_tip"];
    assert!((moved - truth[0]["nose_tip"]).norm() < 3.0, "{moved}");
    // Export by the steps panel's one-click button, to the default path.
    let glb = h.state().default_path(Pick::ExportMesh);
    assert_eq!(glb, dir.join("front-head.glb"));
    let button = format!("Export {}", glb.file_name().unwrap().to_string_lossy());
    h.get_by_label(&button).click();
    h.run_steps(2);
    assert!(h.state().last_error().is_none(), "{:?}", h.state().messages);
    assert_eq!(step(h.state()), Step::Export);
    let mesh = face_core::io::definition::read_mesh(&glb).unwrap();
    assert!(mesh.positions.len() >= h.state().model().model.mesh.positions.len());
    // Metric and upright: a head about 20-30 cm tall, y up.
    let (lo, hi) = mesh
        .positions
        .iter()
        .fold(([f64::MAX; 3], [f64::MIN; 3]), |(lo, hi), p| {
            (
                [lo[0].min(p.x), lo[1].min(p.y), lo[2].min(p.z)],
                [hi[0].max(p.x), hi[1].max(p.y), hi[2].max(p.z)],
            )
        });
    let height = hi[1] - lo[1];
    assert!(height > 0.2 && height < 0.35, "the head is {height} m tall");
}

#[test]
fn the_anchors_lay_every_point_out_near_its_feature() {
    // The paper's rig (person-1) and a phone's 26 mm front photo (phone-1,
    // whose profile, seen from behind the ear, hides the chin).
    for (example, views) in [
        ("person-1", &[View::Front, View::Profile][..]),
        ("phone-1", &[View::Front][..]),
    ] {
        let dir = scratch(&format!("anchors-{example}"));
        let mut h = app_sized(photos(example), &dir, vec2(1280.0, 800.0));
        let truth = truth(example);
        for &view in views {
            click_anchors(&mut h, view, &truth);
            let k = slot(view);
            let placed = h.state().document().placed(view);
            let face = (truth[k]["chin"] - truth[k]["nasion"]).norm();
            let mut errors: Vec<f64> = truth[k]
                .iter()
                .filter_map(|(n, p)| Some((placed.get(n)? - p).norm() / face))
                .collect();
            errors.sort_by(f64::total_cmp);
            let median = errors[errors.len() / 2];
            let worst = errors[errors.len() - 1];
            eprintln!(
                "{example} {view}: {} points, median {median:.3}, worst {worst:.3} of nasion-chin",
                errors.len()
            );
            assert!(errors.len() >= 15, "{view}: {} points", errors.len());
            assert!(
                median < 0.08,
                "{example} {view}: median {median:.3} of the face"
            );
            assert!(
                worst < 0.25,
                "{example} {view}: worst {worst:.3} of the face"
            );
        }
    }
    let dir = scratch("anchors-undo");
    let mut h = app_sized(photos("person-1"), &dir, vec2(1280.0, 800.0));
    click_anchors(&mut h, View::Profile, &truth("person-1"));
    // Undo takes the last anchor and its layout back in one step.
    let ctx = h.ctx.clone();
    h.state_mut().run(&ctx, Command::Undo);
    assert_eq!(
        h.state().next_anchor(View::Profile).map(|a| a.0),
        Some("eye_r_outer")
    );
    assert_eq!(h.state().document().placed(View::Profile).len(), 2);
    assert!(
        h.state().ui.selected.is_none(),
        "the undone anchor is not selected"
    );
}

#[test]
fn a_real_portrait_asks_for_its_anchors_and_lays_out_from_them() {
    let photo = root().join("../shared/data/photos/astronaut.png");
    if !photo.exists() {
        eprintln!("skipped: {} not found", photo.display());
        return;
    }
    let dir = scratch("portrait");
    let mut h = app(None, &dir);
    let ctx = h.ctx.clone();
    h.state_mut()
        .run(&ctx, Command::OpenPhoto(View::Front, photo));
    settle(&mut h);
    assert!(h.state().last_error().is_none(), "{:?}", h.state().messages);
    assert_eq!(h.state().document().sizes[0], Some([512, 512]));
    assert!(
        h.state().document().placed(View::Front).is_empty(),
        "nothing is guessed before the anchors"
    );
    // Eye corners and chin of a face in the upper middle of the portrait.
    let clicks = [(205.0, 195.0), (300.0, 195.0), (252.0, 330.0)];
    for (x, y) in clicks {
        click_image(&mut h, View::Front, Point2::new(x, y));
    }
    let placed = h.state().document().placed(View::Front);
    // Every feature but the back of the head and those whose surface the
    // generic head turns away from the camera (the top of the skull, the
    // jaw angles at the silhouette).
    assert!((25..=32).contains(&placed.len()), "{:?}", placed.keys());
    assert!((placed["chin"] - Point2::new(252.0, 330.0)).norm() < 0.01);
    assert!(placed["nose_tip"].y > 195.0 && placed["nose_tip"].y < 330.0);
    assert!(placed["glabella"].y < 195.0 && placed["glabella"].y > 100.0);
    // One photo: a head all the same, its depth from the prior, and said so.
    let e = h.state().derived.estimate.clone().unwrap().unwrap();
    assert_eq!(e.seen, [true, false]);
    assert!(e.summary().contains("one photo"), "{}", e.summary());
    let a = h.state().adaptation().expect("a one-photo head");
    assert!(h.state().derived.frame.is_some(), "the 3D view shows it");
    let px: Vec<f64> = a.residuals.iter().filter_map(|r| r.px[0]).collect();
    let rms = (px.iter().map(|e| e * e).sum::<f64>() / px.len() as f64).sqrt();
    assert!(
        px.len() == placed.len() && rms < 10.0,
        "{} marks, rms {rms:.1} px",
        px.len()
    );
    // The profile view has no photo: nothing is placed on it.
    h.state_mut()
        .run(&ctx, Command::LayoutMissing(View::Profile));
    assert!(h.state().document().placed(View::Profile).is_empty());
    let e = h.state().last_error().unwrap();
    assert!(e.contains("open the profile photo first"), "{e}");
}

#[test]
fn the_typed_path_prompt_exports_and_stays_open_with_the_error() {
    let dir = scratch("prompt");
    let mut h = app(Some(example()), &dir);
    let ctx = h.ctx.clone();
    h.state_mut().run(&ctx, Command::Prompt(Pick::ExportMesh));
    h.run_steps(2);
    let prompt = h.state().ui.prompt.clone().expect("the prompt is open");
    assert!(prompt.text.ends_with(".glb"), "{}", prompt.text);
    // A folder that does not exist: the prompt stays, saying why.
    // (The example's default path is inside the repository: not written.)
    let bad = dir.join("no/such/folder/head.glb");
    h.state_mut().run(&ctx, Command::PromptAnswer(bad.clone()));
    let note = h
        .state()
        .ui
        .prompt
        .as_ref()
        .and_then(|p| p.note.clone())
        .expect("still open");
    assert!(note.contains("no/such/folder"), "{note}");
    // Typed into the field, Enter writes the head.
    let good = dir.join("typed.glb");
    let ctx = h.ctx.clone();
    h.state_mut().run(&ctx, Command::PromptText(String::new()));
    h.run_steps(1);
    let field = h.get_by_role(egui::accesskit::Role::TextInput);
    field.focus();
    h.run_steps(1);
    h.get_by_role(egui::accesskit::Role::TextInput)
        .type_text(&good.display().to_string());
    h.run_steps(1);
    assert_eq!(
        h.state().ui.prompt.as_ref().unwrap().text,
        good.display().to_string()
    );
    h.key_press(egui::Key::Enter);
    h.run_steps(2);
    assert!(good.exists(), "{:?}", h.state().messages);
    assert!(h.state().ui.prompt.is_none());
    // The one-click export (and Ctrl+E) now writes there again, while the
    // front photo is this person's: another one is another person's head.
    assert_eq!(h.state().default_path(Pick::ExportMesh), good);
    let other = dir.join("another-front.jpg");
    std::fs::copy(root().join("assets/examples/person-1/front.jpg"), &other).unwrap();
    h.state_mut()
        .run(&ctx, Command::OpenPhoto(View::Front, other.clone()));
    settle(&mut h);
    assert_eq!(
        h.state().default_path(Pick::ExportMesh),
        dir.join("another-front-head.glb")
    );
    // Nor do the steps say this head was written.
    assert_eq!(h.state().exported(), None);
    assert_ne!(step(h.state()), Step::Export);
}

#[test]
fn recovery_keeps_each_sessions_work_until_restored_or_discarded() {
    let dir = scratch("sessions");
    // Session 1 edits and crashes.
    let mut h = app(Some(example()), &dir);
    let at = h.state().mark_on_screen(View::Front, "chin").unwrap();
    drag(&mut h, at, vec2(0.0, 12.0));
    h.state_mut().autosave_now();
    let first = h.state().recovery_file().to_path_buf();
    let edited = h.state().document().clone();
    drop(h);
    let kept = std::fs::read(&first).unwrap();
    // Session 2 works on something else while the banner is up.
    let mut h = app(Some(example()), &dir);
    assert!(h.state().has_recovery());
    let at = h.state().mark_on_screen(View::Front, "nose_tip").unwrap();
    drag(&mut h, at, vec2(10.0, 0.0));
    h.state_mut().autosave_now();
    assert_ne!(h.state().recovery_file(), first);
    assert_eq!(
        std::fs::read(&first).unwrap(),
        kept,
        "the waiting file is not overwritten"
    );
    let own = h.state().recovery_file().to_path_buf();
    // Restore: the work, its photos; the waiting file is now this session's.
    let ctx = h.ctx.clone();
    h.state_mut().run(&ctx, Command::Restore);
    settle(&mut h);
    assert_eq!(h.state().document().marks, edited.marks);
    assert!(h.state().photo_loaded(View::Front) && h.state().photo_loaded(View::Profile));
    assert!(!first.exists() && own.exists());
    drop(h);
    // Session 3 discards what session 2 kept: only that file goes.
    let mut h = app(None, &dir);
    assert!(h.state().has_recovery());
    let ctx = h.ctx.clone();
    h.state_mut().run(&ctx, Command::DiscardRecovery);
    assert!(!own.exists());
    assert!(!h.state().has_recovery());
}

#[test]
fn in_a_small_window_the_photos_keep_300_px_and_the_panels_collapse() {
    let dir = scratch("small");
    let mut h = app_sized(vec![example()], &dir, vec2(1024.0, 700.0));
    for k in 0..2 {
        let w = h.state().ui.photos[k].rect.width();
        assert!(w >= 300.0, "photo {k} is {w} px wide");
    }
    let before = h.state().ui.photos[0].rect.width();
    let ctx = h.ctx.clone();
    let mut open = h.state().ui.panels;
    open.left = false;
    open.right = false;
    h.state_mut().run(&ctx, Command::Panels(open));
    h.run_steps(8);
    let after = h.state().ui.photos[0].rect.width();
    assert!(after > before + 150.0, "{before} -> {after}");
}

#[test]
fn a_left_drag_off_the_points_does_not_pan_and_undo_to_the_saved_state_is_clean() {
    let dir = scratch("small-things");
    let mut h = app(Some(example()), &dir);
    let rect = h.state().ui.photos[0].rect;
    let centre = h.state().ui.photos[0].centre;
    drag(&mut h, rect.left_top() + vec2(20.0, 60.0), vec2(40.0, 30.0));
    assert_eq!(
        h.state().ui.photos[0].centre,
        centre,
        "a left drag off the points pans nothing"
    );
    let project = dir.join("p.faceproj.json");
    let ctx = h.ctx.clone();
    h.state_mut().run(&ctx, Command::SaveAs(project));
    let at = h.state().mark_on_screen(View::Front, "chin").unwrap();
    drag(&mut h, at, vec2(6.0, 0.0));
    assert!(h.state().title().ends_with('*'));
    h.state_mut().run(&ctx, Command::Undo);
    assert!(!h.state().dirty(), "{}", h.state().title());
    assert!(!h.state().title().ends_with('*'));
}

#[test]
fn the_first_screen_shows_the_steps_not_an_error() {
    let dir = scratch("first");
    let mut h = app(None, &dir);
    assert_eq!(step(h.state()), Step::OpenPhotos);
    assert!(h.query_by_label("Open front photo…").is_some());
    assert!(h.query_by_label("Open profile photo…").is_some());
    assert!(
        h.query_by_label("No head yet: open the two photos first.")
            .is_some()
    );
    h.snapshot("first_screen");
}

#[test]
fn restored_work_is_kept_at_once_and_closing_saves_through_the_prompt() {
    let dir = scratch("restore-close");
    let mut h = app(Some(example()), &dir);
    let at = h.state().mark_on_screen(View::Front, "chin").unwrap();
    drag(&mut h, at, vec2(0.0, 9.0));
    h.state_mut().autosave_now();
    drop(h);
    let mut h = app(None, &dir);
    let offer = h.state().recovery_offer().unwrap();
    assert!(
        offer.contains("front.jpg") && offer.contains("points"),
        "{offer}"
    );
    let ctx = h.ctx.clone();
    h.state_mut().run(&ctx, Command::Restore);
    // Kept in this session's file before any edit: a crash now loses nothing.
    assert!(h.state().recovery_file().exists());
    // Close, Save: no project yet, so the prompt asks where; saving closes.
    h.state_mut()
        .run(&ctx, Command::Close(face_app::app::CloseChoice::Save));
    assert!(h.state().ui.prompt.is_some() && !h.state().ui.close_ok);
    let project = dir.join("kept.faceproj.json");
    h.state_mut()
        .run(&ctx, Command::PromptAnswer(project.clone()));
    assert!(project.exists(), "{:?}", h.state().messages);
    assert!(h.state().ui.close_ok, "closed once saved");
    // A views file exported for face-cli names the photos (relative to it).
    let views = dir.join("for-cli.json");
    h.state_mut().run(&ctx, Command::ExportViews(views.clone()));
    let file = read_views(&views).unwrap();
    assert!(
        file.images[0].as_ref().is_some_and(|p| p.exists()),
        "{:?}",
        file.images
    );
}

#[test]
fn a_second_photo_being_anchored_keeps_the_one_photo_head() {
    let dir = scratch("second-photo");
    let [front, profile] = [0, 1].map(|k| photos("person-1")[k].clone());
    let mut h = app_sized(vec![front], &dir, vec2(1280.0, 800.0));
    let truth = truth("person-1");
    click_anchors(&mut h, View::Front, &truth);
    assert!(h.state().adaptation().is_some(), "a one-photo head");
    assert_eq!(step(h.state()), Step::OpenPhotos);
    let button = format!(
        "Export {}",
        h.state()
            .default_path(Pick::ExportMesh)
            .file_name()
            .unwrap()
            .to_string_lossy()
    );
    assert!(
        h.query_by_label(&button).is_some(),
        "step 1 offers the export"
    );
    let ctx = h.ctx.clone();
    h.state_mut()
        .run(&ctx, Command::OpenPhoto(View::Profile, profile));
    settle(&mut h);
    click_image(&mut h, View::Profile, truth[1]["nose_tip"]);
    let e = h.state().derived.estimate.clone().unwrap().unwrap();
    assert_eq!(
        e.seen,
        [true, false],
        "the half-anchored profile is left out"
    );
    assert!(h.state().adaptation().is_some());
    for name in ["chin", "eye_r_outer"] {
        click_image(&mut h, View::Profile, truth[1][name]);
    }
    let e = h.state().derived.estimate.clone().unwrap().unwrap();
    assert_eq!(e.seen, [true, true]);
    assert!(h.state().adaptation().is_some());
}

#[test]
fn a_path_typed_and_answered_in_one_frame_stays_whole_in_the_prompt() {
    let dir = scratch("prompt-fast");
    let mut h = app(Some(example()), &dir);
    let ctx = h.ctx.clone();
    h.state_mut().run(&ctx, Command::Prompt(Pick::Open));
    // It starts in the last folder, ready for a name typed after it.
    let start = h.state().ui.prompt.as_ref().unwrap().text.clone();
    assert!(start.ends_with(std::path::MAIN_SEPARATOR), "{start}");
    h.state_mut().run(&ctx, Command::PromptText(String::new()));
    h.run_steps(2);
    h.get_by_role(egui::accesskit::Role::TextInput).focus();
    h.run_steps(1);
    // The last characters and Enter reach the same frame.
    let missing = dir.join("zzzz-missing.jpg").display().to_string();
    let events = &mut h.input_mut().events;
    events.push(egui::Event::Text(missing.clone()));
    for pressed in [true, false] {
        events.push(egui::Event::Key {
            key: egui::Key::Enter,
            physical_key: None,
            pressed,
            repeat: false,
            modifiers: egui::Modifiers::NONE,
        });
    }
    h.step();
    h.run_steps(2);
    let prompt = h
        .state()
        .ui
        .prompt
        .clone()
        .expect("the prompt stays on a failure");
    assert!(prompt.note.is_some(), "no error shown");
    assert_eq!(prompt.text, missing, "the field lost what was typed last");
}

#[test]
fn a_photo_opened_by_a_relative_name_offers_its_folder_whole() {
    // Tests run in the crate's folder: this photo's name is relative, as a
    // bare name on the command line is. The prompts then offered "/" (the
    // empty parent) and a bare name that said no folder.
    let relative = PathBuf::from("../../assets/examples/phone-1/front.jpg");
    assert!(relative.exists());
    let dir = scratch("relative");
    let mut h = app(None, &dir);
    let ctx = h.ctx.clone();
    h.state_mut()
        .run(&ctx, Command::OpenPhoto(View::Front, relative.clone()));
    settle(&mut h);
    let folder = std::fs::canonicalize(&relative)
        .unwrap()
        .parent()
        .unwrap()
        .to_path_buf();
    let open = h.state().default_path(Pick::Photo(View::Profile));
    assert!(open.is_absolute() && open == folder, "{}", open.display());
    let save = h.state().default_path(Pick::SaveAs);
    assert_eq!(save, folder.join("front-head.faceproj.json"));
}

#[test]
fn an_obj_export_says_the_expressions_need_a_glb() {
    let dir = scratch("obj");
    let mut h = app(Some(example()), &dir);
    let ctx = h.ctx.clone();
    let path = dir.join("head.obj");
    h.state_mut().run(&ctx, Command::ExportMesh(path.clone()));
    assert!(path.exists());
    let said = h.state().messages.last().unwrap().text.clone();
    assert!(
        said.contains("An OBJ holds no expressions: export a .glb for its 53"),
        "{said}"
    );
}
