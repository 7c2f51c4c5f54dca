//! The real app in egui_kittest, rendered with wgpu (lavapipe or Mesa GL
//! where there is no GPU): open the example person, drag a point, undo,
//! drop bad files, recover unsaved work, export as `face-cli` does, and
//! snapshots of the main screen and of the 3D view.
#![allow(clippy::unwrap_used, clippy::expect_used)]
mod common;

use common::*;
use egui::vec2;
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use face_app::FaceApp;
use face_app::app::Command;
use face_app::document::{CameraMode, Mark};
use face_core::adapt::{AdaptOptions, adapt_with};
use face_core::camera::View;
use face_core::io::output::{Frame, mesh_files};
use face_core::io::views::read_views;

#[test]
fn dragging_a_point_moves_it_the_mesh_and_its_residual_and_undo_brings_all_back() {
    let dir = scratch("drag");
    let mut h = app(Some(example()), &dir);
    let app = h.state();
    assert!(app.last_error().is_none(), "{:?}", app.messages);
    let model = &app.model().model;
    let nose = model.features[model.feature_index("nose_tip").unwrap()].vertex as usize;
    let before_mark = mark(&h, View::Front, "nose_tip").unwrap();
    let before_vertex = h.state().adaptation().unwrap().vertices[nose];
    let before_residual = h.state().derived.residual_px[0]["nose_tip"];
    let at = h.state().mark_on_screen(View::Front, "nose_tip").unwrap();
    let scale = h.state().ui.photos[0].mapping.unwrap().1;

    drag(&mut h, at, vec2(24.0, 12.0));

    let Some(Mark::At(after)) = mark(&h, View::Front, "nose_tip") else {
        panic!("the nose tip is no longer placed");
    };
    let Mark::At(before) = before_mark else {
        panic!("the example places the nose tip")
    };
    let moved = after - before;
    assert!(
        (moved.x - 24.0 / scale as f64).abs() < 0.5 && (moved.y - 12.0 / scale as f64).abs() < 0.5,
        "the mark moved by {moved:?} image px, the pointer by (24, 12) screen px at scale {scale}"
    );
    let after_vertex = h.state().adaptation().unwrap().vertices[nose];
    assert!(
        (after_vertex - before_vertex).norm() > 0.05,
        "the mesh did not follow: {before_vertex} -> {after_vertex}"
    );
    let after_residual = h.state().derived.residual_px[0]["nose_tip"];
    assert!(
        (after_residual - before_residual).abs() > 0.5,
        "residual {before_residual} -> {after_residual}"
    );
    assert!(h.state().dirty());

    // The whole drag is one undo step; redo replays it.
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    h.run_steps(2);
    assert_eq!(mark(&h, View::Front, "nose_tip"), Some(before_mark));
    assert_eq!(
        h.state().adaptation().unwrap().vertices[nose],
        before_vertex
    );
    h.key_press_modifiers(
        egui::Modifiers::COMMAND | egui::Modifiers::SHIFT,
        egui::Key::Z,
    );
    h.run_steps(2);
    assert_eq!(mark(&h, View::Front, "nose_tip"), Some(Mark::At(after)));

    // Select, nudge with the keyboard, hide, remove.
    h.key_press(egui::Key::ArrowRight);
    h.run_steps(2);
    assert_eq!(
        mark(&h, View::Front, "nose_tip"),
        Some(Mark::At(after + nalgebra::Vector2::new(1.0, 0.0)))
    );
    h.key_press(egui::Key::H);
    h.run_steps(2);
    assert_eq!(mark(&h, View::Front, "nose_tip"), Some(Mark::Hidden));
    h.key_press(egui::Key::Delete);
    h.run_steps(2);
    assert_eq!(mark(&h, View::Front, "nose_tip"), None);
}

#[test]
fn the_adaptation_after_a_drag_fits_in_two_frames_at_60_hz_in_a_debug_build() {
    let dir = scratch("speed");
    let mut h = app(Some(example()), &dir);
    // This debug build checks our own debug assertions on every step; the
    // release build's figure, well inside one 60 Hz frame, is criterion's
    // (docs/benchmarks.md). Here: inside two frames.
    let [ms, _] = fastest_of_drags(&mut h);
    assert!(ms < 33.3, "adapting after a drag took {ms:.1} ms");
}

/// The fastest adaptation and camera estimate (ms) of three drags of the
/// chin, down, up and down again: the other tests running beside this one
/// share the CPU, and the fastest of three is what the code takes.
fn fastest_of_drags(h: &mut Harness<'_, FaceApp>) -> [f64; 2] {
    let mut fastest = [f64::INFINITY; 2];
    for dy in [10.0, -10.0, 10.0] {
        let at = h.state().mark_on_screen(View::Front, "chin").unwrap();
        drag(h, at, vec2(0.0, dy));
        let d = &h.state().derived;
        fastest[0] = fastest[0].min(d.adapt_ms);
        fastest[1] = fastest[1].min(d.estimate_ms);
    }
    fastest
}

#[test]
fn bad_files_show_an_error_and_change_nothing() {
    let dir = scratch("bad");
    let mut h = app(Some(example()), &dir);
    let front = std::fs::read(root().join("assets/examples/person-1/front.jpg")).unwrap();
    let cases = [
        ("notes.jpg", b"this is not a photo".to_vec()),
        ("truncated.jpg", front[..front.len() / 3].to_vec()),
        (
            "broken.faceproj.json",
            b"{\"format\": \"face-project/1\", \"views\": ".to_vec(),
        ),
        (
            "wrong.faceproj.json",
            b"{\"format\": \"face-project/1\", \"views\": {\"format\": \"face-views/1\"}}".to_vec(),
        ),
    ];
    let centre = h.state().ui.photos[0].rect.center();
    for (name, bytes) in cases {
        let path = dir.join(name);
        std::fs::write(&path, bytes).unwrap();
        let doc = h.state().document().clone();
        let version = h.state().history.version;
        drop_file(&mut h, &path, centre);
        let e = h
            .state()
            .last_error()
            .unwrap_or_else(|| panic!("{name}: no error shown"))
            .to_string();
        assert!(
            e.contains(name),
            "{name}: the error does not name the file: {e}"
        );
        assert_eq!(h.state().document(), &doc, "{name} changed the document");
        assert_eq!(h.state().history.version, version, "{name}");
    }
}

#[test]
fn unsaved_work_is_recovered_after_a_crash() {
    let dir = scratch("recover");
    let mut h = app(Some(example()), &dir);
    let project = dir.join("p.faceproj.json");
    let ctx = h.ctx.clone();
    h.state_mut().run(&ctx, Command::SaveAs(project.clone()));
    let at = h.state().mark_on_screen(View::Profile, "chin").unwrap();
    drag(&mut h, at, vec2(-15.0, 0.0));
    h.state_mut().autosave_now();
    let edited = h.state().document().clone();
    drop(h); // a crash: nothing saved but the recovery file
    let mut h = app(None, &dir);
    assert!(h.state().has_recovery());
    let ctx = h.ctx.clone();
    h.state_mut().run(&ctx, Command::Restore);
    h.run_steps(2);
    assert_eq!(h.state().document().marks, edited.marks);
    assert_eq!(h.state().document().camera, edited.camera);
    assert_eq!(h.state().project_path(), Some(project.as_path()));
    assert!(
        h.state().dirty(),
        "restored work is not in the project file yet"
    );
}

#[test]
fn a_saved_project_opens_as_it_was_and_closing_unsaved_asks_first() {
    let dir = scratch("save");
    let mut h = app(Some(example()), &dir);
    let at = h.state().mark_on_screen(View::Front, "chin").unwrap();
    drag(&mut h, at, vec2(5.0, 5.0));
    let project = dir.join("person.faceproj.json");
    let ctx = h.ctx.clone();
    h.state_mut().run(&ctx, Command::SaveAs(project.clone()));
    assert!(!h.state().dirty());
    let saved = h.state().document().clone();
    let text = std::fs::read_to_string(&project).unwrap();
    assert!(text.contains("\"face-project/1\""), "{text}");
    let h2 = app(Some(project.clone()), &dir);
    assert_eq!(h2.state().document().marks, saved.marks);
    assert_eq!(h2.state().project_path(), Some(project.as_path()));
    let a = h2.state().document().photos[0].clone().unwrap();
    assert!(
        a.exists(),
        "the photo path resolves relative to the project: {a:?}"
    );

    // Closing with changes opens the dialog and cancels the close.
    let at = h.state().mark_on_screen(View::Front, "chin").unwrap();
    drag(&mut h, at, vec2(5.0, 5.0));
    h.input_mut()
        .viewports
        .entry(egui::ViewportId::ROOT)
        .or_default()
        .events
        .push(egui::ViewportEvent::Close);
    h.run_steps(2);
    assert_eq!(h.state().ui.leaving, Some(face_app::app::Leaving::Close));
}

#[test]
fn the_exported_head_has_the_bytes_face_cli_writes() {
    let dir = scratch("export");
    let mut h = app(Some(example()), &dir);
    let at = h.state().mark_on_screen(View::Front, "mouth_l").unwrap();
    drag(&mut h, at, vec2(3.0, -4.0));
    let ctx = h.ctx.clone();
    let (views, glb, report) = (
        dir.join("views.json"),
        dir.join("head.glb"),
        dir.join("report.json"),
    );
    h.state_mut().run(&ctx, Command::ExportViews(views.clone()));
    h.state_mut().run(&ctx, Command::ExportMesh(glb.clone()));
    h.state_mut()
        .run(&ctx, Command::ExportReport(report.clone()));
    assert!(h.state().last_error().is_none(), "{:?}", h.state().messages);
    // What face-cli adapt --views views.json --out head.glb does.
    let file = read_views(&views).unwrap();
    let model = face_core::io::output::shipped_head().unwrap();
    let a = adapt_with(
        &model.model,
        &file.views().unwrap(),
        &AdaptOptions::default(),
    )
    .unwrap();
    // With the texture face-cli makes from the same photos.
    let paths = [0, 1].map(|k| file.images[k].as_deref());
    let (photos, warnings) = face_detect::photo::read_for_texture(paths, file.sizes);
    assert!(warnings.is_empty(), "{warnings:?}");
    let rig = file.views().unwrap().rig;
    let photos: Vec<face_core::texture::Photo> = photos
        .iter()
        .zip([rig.front, rig.profile])
        .map(|(image, camera)| face_core::texture::Photo {
            camera,
            image: image.as_ref().unwrap(),
        })
        .collect();
    let mesh = &model.model.mesh;
    let texture = face_core::texture::texture(
        &mesh.triangles,
        mesh.uvs.as_ref(),
        &a.vertices,
        face_core::texture::mirror_plane(&model.model, &a).as_ref(),
        &photos,
        2048,
    )
    .unwrap()
    .encoded(face_core::texture::ImageFormat::Png);
    let expressions = face_core::io::output::expressions_of(
        &model,
        &a,
        file.units,
        face_core::expressions::Transfer::Copy,
    );
    assert_eq!(expressions.as_ref().map(|e| e.names.len()), Some(53));
    let cli = mesh_files(
        &model.model.mesh,
        &a,
        file.units,
        Frame::Model,
        "",
        &glb,
        face_core::io::output::Attached {
            texture: Some(&texture),
            expressions: expressions.as_ref(),
        },
    );
    assert_eq!(cli.len(), 1);
    assert!(
        std::fs::read(&glb).unwrap() == cli[0].1,
        "the app's GLB differs from face-cli's"
    );
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert_eq!(r["format"], "face-report/1");
    // An unknown extension is refused without writing.
    h.state_mut()
        .run(&ctx, Command::ExportMesh(dir.join("head.stl")));
    assert!(h.state().last_error().unwrap().contains(".glb or .obj"));
    assert!(!dir.join("head.stl").exists());
}

/// Where the smoke test in a real window finds the example's nose tip.
const SMOKE_NOSE: (f32, f32) = (456.0, 424.0);

#[test]
fn snapshots_of_the_main_screen_and_the_3d_view() {
    let dir = scratch("snap");
    let mut h = app(Some(example()), &dir);
    h.run_steps(2);
    // The status bar shows a timing and the example's absolute path.
    h.mask(egui::Rect::from_min_max(
        egui::pos2(0.0, 770.0),
        egui::pos2(1280.0, 800.0),
    ));
    h.snapshot("main_screen");
    // scripts/app-smoke.sh drags the nose tip where this layout puts it.
    let nose = h.state().mark_on_screen(View::Front, "nose_tip").unwrap();
    assert!(
        (nose - egui::pos2(SMOKE_NOSE.0, SMOKE_NOSE.1)).length() < 3.0,
        "the nose tip is at {nose:?}: update SMOKE_NOSE and scripts/app-smoke.sh"
    );
    let image = h.render().unwrap();
    let rect = face_app::panels::view_3d_rect(&h.ctx).unwrap();
    let ppp = h.ctx.pixels_per_point();
    let (x, y) = ((rect.min.x * ppp) as u32, (rect.min.y * ppp) as u32);
    let (w, hh) = ((rect.width() * ppp) as u32, (rect.height() * ppp) as u32);
    let view = image::imageops::crop_imm(&image, x, y, w, hh).to_image();
    // Not blank: the head covers a good part of the view, lit unevenly.
    let lum: Vec<u32> = view
        .pixels()
        .map(|p| p[0] as u32 + p[1] as u32 + p[2] as u32)
        .collect();
    let bright = lum.iter().filter(|&&l| l > 300).count() as f64 / lum.len() as f64;
    assert!(
        bright > 0.2,
        "the head covers only {:.0}% of the 3D view",
        bright * 100.0
    );
    egui_kittest::image_snapshot(&view, "view_3d");
}

#[test]
fn a_camera_drag_is_one_undo_step_and_moves_the_head() {
    let dir = scratch("camera");
    let mut h = app(Some(example()), &dir);
    let ctx = h.ctx.clone();
    let start = h.state().document().camera;
    let scale = h.state().adaptation().unwrap().rigid.pose.scale;
    for f in [2450.0, 2500.0, 2550.0] {
        let c = face_core::io::views::PairCamera {
            focal_px: f,
            ..start
        };
        h.state_mut().run(&ctx, Command::Camera(c));
    }
    h.state_mut().run(&ctx, Command::EndDrag);
    h.run_steps(2);
    assert_eq!(h.state().document().camera.focal_px, 2550.0);
    // The same pixels through a longer lens, with the cameras where they were: a smaller head.
    let ratio = h.state().adaptation().unwrap().rigid.pose.scale / scale;
    assert!(
        ratio < 0.97,
        "head scale x{ratio} for a 6% longer focal length"
    );
    h.state_mut().run(&ctx, Command::Undo);
    assert_eq!(h.state().document().camera, start);
    assert!(
        !h.state().history.can_undo(),
        "the three changes were one step"
    );
}

#[test]
fn an_unplaced_point_is_listed_and_placed_by_a_click_on_the_photo() {
    use egui_kittest::kittest::Queryable as _;
    let dir = scratch("place");
    let mut h = app(Some(example()), &dir);
    let ctx = h.ctx.clone();
    h.state_mut()
        .run(&ctx, Command::Select(Some((View::Front, "chin".into()))));
    h.state_mut().run(&ctx, Command::RemoveSelected);
    h.state_mut().run(&ctx, Command::Select(None));
    h.run_steps(2);
    assert_eq!(mark(&h, View::Front, "chin"), None);
    // The front list comes first; its "chin" row selects the unplaced point.
    h.get_all_by_label("chin").next().unwrap().click();
    h.run_steps(2);
    assert_eq!(
        h.state().ui.selected,
        Some((View::Front, "chin".to_string()))
    );
    let target = h.state().ui.photos[0].rect.left_top() + vec2(40.0, 120.0);
    h.hover_at(target);
    h.step();
    h.drag_at(target);
    h.step();
    h.drop_at(target);
    h.run_steps(2);
    let Some(Mark::At(p)) = mark(&h, View::Front, "chin") else {
        panic!(
            "the click did not place the chin (selected: {:?})",
            h.state().ui.selected
        );
    };
    let back = h.state().ui.photos[0].to_screen(p).unwrap();
    assert!(
        back.distance(target) < 2.0,
        "placed at {back:?}, clicked at {target:?}"
    );
}

#[test]
fn closing_after_discard_closes_and_forgets_the_recovery_file() {
    let dir = scratch("close");
    let mut h = app(Some(example()), &dir);
    let at = h.state().mark_on_screen(View::Front, "chin").unwrap();
    drag(&mut h, at, vec2(5.0, 5.0));
    h.state_mut().autosave_now();
    let recovery = h.state().recovery_file().to_path_buf();
    assert!(recovery.exists());
    let ctx = h.ctx.clone();
    h.state_mut()
        .run(&ctx, Command::Close(face_app::app::CloseChoice::Cancel));
    assert!(!h.state().ui.close_ok, "cancel stays");
    h.state_mut()
        .run(&ctx, Command::Close(face_app::app::CloseChoice::Discard));
    assert!(h.state().ui.close_ok);
    assert!(
        !recovery.exists(),
        "a deliberate close leaves no recovery file"
    );
}

#[test]
fn opening_another_file_or_a_new_person_over_unsaved_work_asks_first_and_saves_where_told() {
    use face_app::app::{CloseChoice, Leaving};
    let dir = scratch("open-over");
    let mut h = app(Some(example()), &dir);
    let at = h.state().mark_on_screen(View::Front, "chin").unwrap();
    drag(&mut h, at, vec2(5.0, 5.0));
    let moved = h.state().document().clone();
    let ctx = h.ctx.clone();
    let other = example();
    h.state_mut().run(&ctx, Command::Open(other.clone()));
    assert_eq!(h.state().ui.leaving, Some(Leaving::Open(other.clone())));
    assert_eq!(h.state().document(), &moved, "nothing opened yet");
    h.run_steps(2);
    h.get_by_label("Save changes before opening views.json?");
    // Cancel: the work stays, undo still has the drag.
    h.state_mut().run(&ctx, Command::Close(CloseChoice::Cancel));
    assert_eq!(h.state().ui.leaving, None);
    assert_eq!(h.state().document(), &moved);
    assert!(h.state().dirty() && !h.state().ui.close_ok);
    // Save: no project yet, so the prompt asks where; the file opens once saved.
    h.state_mut().run(&ctx, Command::Open(other.clone()));
    h.state_mut().run(&ctx, Command::Close(CloseChoice::Save));
    assert!(h.state().ui.prompt.is_some());
    let project = dir.join("kept.faceproj.json");
    h.state_mut()
        .run(&ctx, Command::PromptAnswer(project.clone()));
    assert!(project.exists(), "{:?}", h.state().messages);
    assert_eq!(read_project_marks(&project), moved.marks);
    assert_ne!(
        h.state().document().marks,
        moved.marks,
        "the other file is open"
    );
    assert!(
        !h.state().dirty() && !h.state().ui.close_ok,
        "opened, not closed"
    );
    // Don't save: the other file opens at once.
    settle(&mut h);
    let at = h.state().mark_on_screen(View::Front, "chin").unwrap();
    drag(&mut h, at, vec2(5.0, 5.0));
    h.state_mut().run(&ctx, Command::Open(other));
    h.state_mut()
        .run(&ctx, Command::Close(CloseChoice::Discard));
    assert!(!h.state().dirty());
    assert_ne!(h.state().document().marks, moved.marks);
    // A new person (Ctrl+N) over unsaved work asks too, then starts empty.
    settle(&mut h);
    let at = h.state().mark_on_screen(View::Front, "chin").unwrap();
    drag(&mut h, at, vec2(5.0, 5.0));
    // The 3D view zoomed in on this person, as a user looks at a head.
    h.state_mut().run(
        &ctx,
        Command::Orbit(face_app::viewport::Orbit {
            distance: 1.5,
            ..Default::default()
        }),
    );
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::N);
    h.run_steps(2);
    assert_eq!(h.state().ui.leaving, Some(Leaving::New));
    h.get_by_label("Save changes before starting a new person?");
    h.state_mut()
        .run(&ctx, Command::Close(CloseChoice::Discard));
    let doc = h.state().document();
    assert!(doc.photos.iter().all(Option::is_none) && doc.marks.iter().all(|m| m.is_empty()));
    assert!(!h.state().dirty() && h.state().project_path().is_none());
    assert_eq!(
        h.state().ui.orbit,
        Default::default(),
        "the 3D view kept the last head's zoom"
    );
}

fn read_project_marks(path: &std::path::Path) -> [std::collections::BTreeMap<String, Mark>; 2] {
    face_app::project::read_project(path).unwrap().doc.marks
}

#[test]
fn shift_drag_moves_and_shift_wheel_scales_all_points_of_a_photo() {
    let dir = scratch("all");
    let mut h = app(Some(example()), &dir);
    let before = h.state().document().placed(View::Front);
    let scale = h.state().ui.photos[0].mapping.unwrap().1 as f64;
    let start = h.state().ui.photos[0].rect.left_top() + vec2(40.0, 120.0);
    h.event(egui::Event::ModifiersChanged(egui::Modifiers::SHIFT));
    drag(&mut h, start, vec2(30.0, -20.0));
    h.event(egui::Event::ModifiersChanged(egui::Modifiers::NONE));
    let after = h.state().document().placed(View::Front);
    for (name, p) in &before {
        let d = after[name] - p;
        assert!(
            (d.x - 30.0 / scale).abs() < 0.6 && (d.y + 20.0 / scale).abs() < 0.6,
            "{name} moved by {d:?}"
        );
    }
    let ctx = h.ctx.clone();
    h.state_mut().run(&ctx, Command::Undo);
    assert_eq!(
        h.state().document().placed(View::Front),
        before,
        "the move of all points is one undo step"
    );

    // Shift+wheel over the photo scales the points about the pointer.
    let zoom = h.state().ui.photos[0].zoom;
    let centre = h.state().ui.photos[0].rect.center();
    h.hover_at(centre);
    h.event(egui::Event::ModifiersChanged(egui::Modifiers::SHIFT));
    h.step();
    h.event(egui::Event::MouseWheel {
        unit: egui::MouseWheelUnit::Point,
        delta: vec2(0.0, 60.0),
        phase: egui::TouchPhase::Move,
        source: egui::MouseWheelSource::Unknown,
        modifiers: egui::Modifiers::SHIFT,
    });
    h.run_steps(10);
    h.event(egui::Event::ModifiersChanged(egui::Modifiers::NONE));
    let scaled = h.state().document().placed(View::Front);
    let spread = |m: &std::collections::BTreeMap<String, nalgebra::Point2<f64>>| {
        (m["chin"] - m["head_top"]).norm()
    };
    let ratio = spread(&scaled) / spread(&before);
    assert!(
        ratio > 1.01 && ratio < 1.05,
        "a few wheel steps scale the points a little: x{ratio}"
    );
    assert_eq!(
        h.state().ui.photos[0].zoom,
        zoom,
        "the view itself did not zoom"
    );
}

#[test]
fn a_photo_brought_back_by_undo_is_framed_not_shown_at_the_other_photo_s_zoom() {
    let dir = scratch("zoom-undo");
    let mut h = app(Some(example()), &dir);
    let framed = |h: &Harness<'_, FaceApp>| {
        let s = &h.state().ui.photos[0];
        (s.zoom, s.centre)
    };
    let first = framed(&h);
    let ctx = h.ctx.clone();
    let other = root().join("assets/examples/phone-1/front.jpg");
    h.state_mut()
        .run(&ctx, Command::OpenPhoto(View::Front, other.clone()));
    settle(&mut h);
    assert_eq!(h.state().history.doc.photos[0].as_ref(), Some(&other));
    let opened = framed(&h);
    // Zoom well into the other photo, then undo its opening.
    h.hover_at(h.state().ui.photos[0].rect.center());
    h.step();
    h.event(egui::Event::MouseWheel {
        unit: egui::MouseWheelUnit::Point,
        delta: vec2(0.0, 300.0),
        phase: egui::TouchPhase::Move,
        source: egui::MouseWheelSource::Unknown,
        modifiers: egui::Modifiers::NONE,
    });
    h.run_steps(5);
    assert_ne!(framed(&h), opened, "the wheel did not zoom");
    h.state_mut().run(&ctx, Command::Undo);
    h.run_steps(2);
    assert_eq!(framed(&h), first);
}

#[test]
fn the_rigid_stage_shows_the_rigid_mesh_and_its_larger_residuals() {
    let dir = scratch("stage");
    let mut h = app(Some(example()), &dir);
    let mean = |h: &Harness<'_, FaceApp>| {
        let r = &h.state().derived.residual_px[0];
        r.values().sum::<f64>() / r.len() as f64
    };
    let full = mean(&h);
    let ctx = h.ctx.clone();
    let settings = face_app::project::Settings {
        stage: face_app::project::Shown::Rigid,
        ..h.state().settings
    };
    h.state_mut().run(&ctx, Command::Settings(settings));
    h.run_steps(2);
    let rigid = mean(&h);
    let a = h.state().adaptation().unwrap();
    assert_eq!(
        h.state().shown_vertices().unwrap(),
        a.rigid_vertices.as_slice()
    );
    assert!(
        rigid > full + 0.5,
        "front residuals: rigid {rigid:.2} px, non-rigid {full:.2} px"
    );
}

#[test]
fn the_prior_stage_shows_the_priors_mesh_and_a_misplaced_point_is_flagged() {
    let dir = scratch("prior");
    let mut h = app(Some(example()), &dir);
    let ctx = h.ctx.clone();
    assert!(
        h.state().derived.suspect.is_empty(),
        "the example's marks are good"
    );
    let full = h.state().shown_vertices().unwrap().to_vec();
    let settings = face_app::project::Settings {
        stage: face_app::project::Shown::Prior,
        ..h.state().settings
    };
    h.state_mut().run(&ctx, Command::Settings(settings));
    h.run_steps(2);
    let a = h.state().adaptation().unwrap();
    assert!(a.prior.is_some(), "the shipped head has its prior");
    let prior = h.state().shown_vertices().unwrap();
    assert_ne!(
        prior,
        full.as_slice(),
        "the prior's mesh is not the full one"
    );
    assert_ne!(prior, a.rigid_vertices.as_slice());

    // The chin marked 2 cm low in the profile (48 px at f 2400 px and 100
    // cm): the prior distrusts it and the photo rings it.
    let Some(Mark::At(chin)) = mark(&h, View::Profile, "chin") else {
        panic!("the example marks the chin");
    };
    let to = nalgebra::Point2::new(chin.x, chin.y + 48.0);
    for cmd in [
        Command::DragTo {
            view: View::Profile,
            name: "chin".into(),
            to,
        },
        Command::EndDrag,
    ] {
        h.state_mut().run(&ctx, cmd);
    }
    h.run_steps(2);
    assert!(
        h.state().derived.suspect.contains("chin"),
        "{:?}",
        h.state().derived.suspect
    );
    let a = h.state().adaptation().unwrap();
    assert!(
        a.warnings.iter().any(|w| w.feature() == Some("chin")),
        "{:?}",
        a.warnings
    );
}

#[test]
fn phone_photos_estimate_both_cameras_and_re_estimate_while_dragging() {
    let dir = scratch("phone");
    let mut h = app(Some(phone_example()), &dir);
    let app = h.state();
    assert!(app.last_error().is_none(), "{:?}", app.messages);
    assert_eq!(app.document().mode, CameraMode::Estimate);
    let setup = &app.document().estimate;
    // The guesses come from the photos' EXIF (26 and 52 mm).
    for (k, lens) in [26.0, 52.0].into_iter().enumerate() {
        let g = setup.focal_px[k].expect("an EXIF guess");
        assert!((g / phone_focal(lens) - 1.0).abs() < 0.01, "{g}");
    }
    let e = app.derived.estimate.as_ref().unwrap().as_ref().unwrap();
    for (k, lens) in [26.0, 52.0].into_iter().enumerate() {
        let f = e.cameras[k].focal_px;
        assert!((f / phone_focal(lens) - 1.0).abs() < 0.08, "{f}");
    }
    assert!(app.adaptation().is_some());
    let first_angle = e.angle_deg;
    // A drag re-estimates from the last estimate. In this debug build, with
    // our own debug assertions, the estimate takes up to two 60 Hz frames
    // and both up to three; the release build takes 7.3 ms for both
    // (docs/benchmarks.md).
    let [total, est] = fastest_of_drags(&mut h);
    let app = h.state();
    let e = app.derived.estimate.as_ref().unwrap().as_ref().unwrap();
    assert_eq!(e.starts, 1, "warm-started");
    assert!(
        est < 33.3 && total < 50.0,
        "estimate {est:.1} ms of {total:.1} ms"
    );
    assert!((e.angle_deg - first_angle).abs() < 5.0);
    // The residuals are measured through the estimated cameras: small but
    // for the chin, dragged 10 screen px (about 100 photo px).
    let worst = app.derived.residual_px[0]
        .iter()
        .filter(|(name, _)| name.as_str() != "chin")
        .map(|(_, r)| *r)
        .fold(0.0, f64::max);
    assert!(worst < 30.0, "{worst} px: {:?}", app.derived.residual_px[0]);
}

#[test]
fn a_locked_focal_length_is_held_and_a_known_length_sets_the_size() {
    let dir = scratch("lock");
    let mut h = app(Some(phone_example()), &dir);
    let ctx = h.ctx.clone();
    let mut setup = h.state().document().estimate.clone();
    let base = h.state().derived.estimate.clone().unwrap().unwrap();
    setup.focal_px[1] = Some(5000.0);
    setup.locked[1] = true;
    h.state_mut().run(&ctx, Command::Estimate(setup.clone()));
    h.run_steps(2);
    let e = h.state().derived.estimate.clone().unwrap().unwrap();
    assert!(
        (e.cameras[1].focal_px - 5000.0).abs() < 1e-6,
        "{}",
        e.cameras[1].focal_px
    );
    // Twice the known length: a head twice as large, cameras twice as far.
    setup.locked[1] = false;
    setup.focal_px[1] = None;
    let mut length = setup.known_length.clone().unwrap();
    length.length *= 2.0;
    setup.known_length = Some(length);
    h.state_mut().run(&ctx, Command::Estimate(setup));
    h.run_steps(2);
    let e = h.state().derived.estimate.clone().unwrap().unwrap();
    let ratio = e.cameras[0].distance / base.cameras[0].distance;
    assert!((ratio - 2.0).abs() < 0.05, "{ratio}");
    // Switching to the orthogonal pair and back keeps the settings.
    let kept = h.state().document().estimate.clone();
    h.state_mut().run(&ctx, Command::Mode(CameraMode::Pair));
    h.state_mut().run(&ctx, Command::EndDrag);
    h.state_mut().run(&ctx, Command::Mode(CameraMode::Estimate));
    h.run_steps(2);
    assert_eq!(h.state().document().estimate, kept);
    let e = h.state().derived.estimate.clone().unwrap().unwrap();
    assert!((e.cameras[0].distance / base.cameras[0].distance - 2.0).abs() < 0.05);
    // Millimetres instead of centimetres: the same head, in other numbers.
    let mut camera = h.state().document().camera;
    camera.units = face_core::io::views::Units::Mm;
    h.state_mut().run(&ctx, Command::Camera(camera));
    h.run_steps(2);
    let mm = h.state().derived.estimate.clone().unwrap().unwrap();
    assert!((mm.cameras[0].distance / e.cameras[0].distance - 10.0).abs() < 0.05);
    assert!(
        (mm.size / e.size - 1.0).abs() < 1e-3,
        "{} vs {}",
        mm.size,
        e.size
    );
}

#[test]
fn a_calibrated_pair_opens_and_adapts() {
    let dir = scratch("calibrated");
    // The phone example's cameras as face-cli resolves them.
    let file = read_views(&phone_example()).unwrap();
    let model = face_core::io::output::shipped_head().unwrap();
    let resolved = face_core::io::resolve::resolve(
        &file,
        &model.model,
        model.units,
        &face_core::calibrate::EstimateOptions::default(),
    )
    .unwrap();
    let text = face_core::io::views::views_json(
        &face_core::io::views::CameraSpec::Calibrated(resolved.views.rig),
        file.units,
        file.side,
        file.marks(),
        file.sizes,
        [None, None],
    );
    let path = dir.join("calibrated.json");
    std::fs::write(&path, text).unwrap();
    let h = app(Some(path), &dir);
    let app = h.state();
    assert!(app.last_error().is_none(), "{:?}", app.messages);
    assert!(matches!(app.document().mode, CameraMode::Calibrated(_)));
    let a = app.adaptation().expect("adapts");
    let cli = adapt_with(&model.model, &resolved.views, &AdaptOptions::default()).unwrap();
    // The rig read back from its rotation matrix differs in the last bits.
    let worst = a
        .vertices
        .iter()
        .zip(&cli.vertices)
        .map(|(p, q)| (p - q).norm())
        .fold(0.0, f64::max);
    assert!(worst < 1e-6, "the CLI's head, within {worst}");
}

#[test]
fn new_photos_start_in_estimate_mode_with_their_exif_focal_length() {
    let dir = scratch("new-phone");
    let mut h = app(None, &dir);
    let front = root().join("assets/examples/phone-1/front.jpg");
    let centre = h.state().ui.photos[0].rect.center();
    drop_file(&mut h, &front, centre);
    assert_eq!(h.state().document().mode, CameraMode::Estimate);
    let setup = &h.state().document().estimate;
    let g = setup.focal_px[0].expect("from EXIF");
    assert!((g / phone_focal(26.0) - 1.0).abs() < 0.01, "{g}");
    assert_eq!(setup.focal_px[1], None);
    // One photo: no estimate yet, and the app says why.
    assert!(h.state().derived.estimate.is_none());
    let why = face_app::guide::no_head_reason(h.state());
    assert!(why.contains("open the two photos"), "{why}");
    // A photo without EXIF in its place takes no guess from the one before.
    let portrait = dir.join("portrait.png");
    image::open(&front)
        .unwrap()
        .thumbnail(600, 800)
        .save(&portrait)
        .unwrap();
    drop_file(&mut h, &portrait, centre);
    assert_eq!(h.state().document().photos[0].as_ref(), Some(&portrait));
    assert_eq!(h.state().document().estimate.focal_px[0], None);
}

#[test]
fn two_photos_on_the_command_line_open_as_front_and_profile() {
    let dir = scratch("two-photos");
    let photos =
        ["front.jpg", "profile.jpg"].map(|n| root().join("assets/examples/phone-1").join(n));
    let h = app_sized(photos.to_vec(), &dir, vec2(1280.0, 800.0));
    let doc = h.state().document();
    assert_eq!(doc.photos[0].as_deref(), Some(photos[0].as_path()));
    assert_eq!(doc.photos[1].as_deref(), Some(photos[1].as_path()));
    assert_eq!(doc.mode, CameraMode::Estimate);
    // Both EXIF focal lengths became the estimate's guesses.
    assert!(doc.estimate.focal_px.iter().all(Option::is_some));
    // Each photo waits for its anchors.
    assert_eq!(h.state().next_anchor(View::Front).unwrap().0, "eye_r_outer");
    assert_eq!(h.state().next_anchor(View::Profile).unwrap().0, "nose_tip");
    assert_eq!(
        face_app::guide::step(h.state()),
        face_app::guide::Step::Anchors
    );
}

#[test]
fn a_window_made_narrow_keeps_both_photos_in_sight() {
    let dir = scratch("narrow");
    let mut h = app(Some(example()), &dir);
    for width in [900.0, 640.0] {
        h.set_size(vec2(width, 480.0));
        h.run_steps(3);
        for k in 0..2 {
            let w = h.state().ui.photos[k].rect.width();
            assert!(
                w >= 150.0,
                "photo {k} is {w} px wide in a {width} px window"
            );
        }
    }
}

#[test]
fn a_point_chosen_on_the_old_photo_is_not_placed_by_a_click_on_a_new_one() {
    // A newcomer's trial: the last anchor clicked stayed chosen, and the
    // first click on the next photo opened placed it there unasked.
    let dir = scratch("select-new-photo");
    let mut h = app(Some(example()), &dir);
    let ctx = h.ctx.clone();
    h.state_mut().run(
        &ctx,
        Command::Select(Some((View::Profile, "nose_tip".into()))),
    );
    let other = root().join("assets/examples/phone-1/front.jpg");
    h.state_mut()
        .run(&ctx, Command::OpenPhoto(View::Profile, other));
    settle(&mut h);
    assert_eq!(h.state().ui.selected, None);
    // A new front photo leaves a chosen profile point be.
    h.state_mut().run(
        &ctx,
        Command::Select(Some((View::Profile, "nose_tip".into()))),
    );
    let front = root().join("assets/examples/phone-1/front.jpg");
    h.state_mut()
        .run(&ctx, Command::OpenPhoto(View::Front, front));
    settle(&mut h);
    assert_eq!(
        h.state().ui.selected,
        Some((View::Profile, "nose_tip".to_string()))
    );
}
