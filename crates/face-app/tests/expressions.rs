//! The expressions panel in the real app (egui_kittest with wgpu, as
//! `tests/app.rs`): its presets and sliders pose the 3D view's head and
//! nothing else — no undo step, the same project file, the same GLB.
#![allow(clippy::unwrap_used, clippy::expect_used)]
mod common;

use common::*;
use egui::accesskit::Role;
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable as _;
use face_app::FaceApp;
use face_app::app::Command;

/// The 3D view's vertex positions (model frame, the document's units).
fn shown(h: &Harness<'_, FaceApp>) -> Vec<glam::Vec3> {
    let frame = &h.state().derived.frame.as_ref().expect("a 3D frame").frame;
    frame
        .vertices
        .iter()
        .map(|v| glam::Vec3::from(v.position))
        .collect()
}

/// A feature's vertex of the shipped head.
fn vertex(h: &Harness<'_, FaceApp>, name: &str) -> usize {
    let model = &h.state().model().model;
    model.features[model.feature_index(name).unwrap()].vertex as usize
}

/// Millimetres per unit of the document.
fn mm(h: &Harness<'_, FaceApp>) -> f32 {
    (h.state().document().camera.units.metres() * 1e3) as f32
}

#[test]
fn the_jaw_open_preset_lowers_the_3d_views_chin_and_changes_no_document() {
    let dir = scratch("expressions");
    let mut h = app(Some(example()), &dir);
    let neutral = shown(&h);
    let doc = h.state().document().clone();
    let version = h.state().history.version;
    assert!(!h.state().history.can_undo());
    let ctx = h.ctx.clone();
    let (glb, project) = (dir.join("neutral.glb"), dir.join("neutral.faceproj.json"));
    h.state_mut().run(&ctx, Command::ExportMesh(glb.clone()));
    h.state_mut().run(&ctx, Command::SaveAs(project.clone()));
    assert!(h.state().last_error().is_none(), "{:?}", h.state().messages);

    // Through the panel, as the user does: open the section, press the preset.
    h.get_by_label("Expressions (53)").click();
    h.run_steps(2);
    h.get_by_label("Jaw open").click();
    h.run_steps(2);
    let names = h
        .state()
        .model()
        .model
        .expressions()
        .unwrap()
        .names()
        .to_vec();
    let jaw = names.iter().position(|n| n == "jawOpen").unwrap();
    assert_eq!(h.state().ui.expressions[jaw], 0.7);
    assert_eq!(
        h.state()
            .ui
            .expressions
            .iter()
            .filter(|&&w| w != 0.0)
            .count(),
        1
    );
    let posed = shown(&h);
    let mm = mm(&h);
    // The model frame's y is up: the lower lip and the chin go down by
    // centimetres, the skull's top stays.
    for name in ["lip_lower", "chin"] {
        let k = vertex(&h, name);
        let dy = (posed[k].y - neutral[k].y) * mm;
        assert!(dy < -8.0, "{name} moved {dy:.1} mm up with the jaw open");
    }
    let top = vertex(&h, "head_top");
    let still = (posed[top] - neutral[top]).length() * mm;
    assert!(still < 0.01, "the head's top moved {still} mm");
    // The normals follow the posed mesh (the view recomputes them).
    let lip = vertex(&h, "lip_lower");
    let frame = &h.state().derived.frame.as_ref().unwrap().frame;
    let n = glam::Vec3::from(frame.vertices[lip].normal);
    assert!((n.length() - 1.0).abs() < 1e-3, "{n}");

    // Nothing but the view changed: no undo step, the same document, and
    // the project and the GLB written now are the neutral ones' bytes.
    assert_eq!(h.state().document(), &doc);
    assert_eq!(h.state().history.version, version);
    assert!(
        !h.state().history.can_undo(),
        "the preset made an undo step"
    );
    assert!(!h.state().dirty());
    let (glb_posed, project_posed) = (dir.join("posed.glb"), dir.join("posed.faceproj.json"));
    h.state_mut()
        .run(&ctx, Command::ExportMesh(glb_posed.clone()));
    h.state_mut()
        .run(&ctx, Command::SaveAs(project_posed.clone()));
    assert!(h.state().last_error().is_none(), "{:?}", h.state().messages);
    assert!(
        std::fs::read(&glb).unwrap() == std::fs::read(&glb_posed).unwrap(),
        "the export while posed differs from the neutral one"
    );
    assert_eq!(
        std::fs::read_to_string(&project).unwrap(),
        std::fs::read_to_string(&project_posed).unwrap()
    );

    // Smile: the mouth corners go up and out; blink: the upper lids down.
    h.get_by_label("Smile").click();
    h.run_steps(2);
    let smile = shown(&h);
    for name in ["mouth_r", "mouth_l"] {
        let k = vertex(&h, name);
        let d = (smile[k] - neutral[k]) * mm;
        assert!(
            d.y > 2.0 && d.x.abs() > 2.0,
            "{name} moved {d} mm in a smile"
        );
        assert!(
            d.x.signum() == neutral[k].x.signum(),
            "{name} moved inwards: {d}"
        );
    }
    let k = vertex(&h, "chin");
    let dy = (smile[k].y - neutral[k].y) * mm;
    assert!(
        dy.abs() < 5.0,
        "the smile preset replaces the open jaw: the chin is {dy:.1} mm down"
    );
    assert_eq!(h.state().ui.expressions[jaw], 0.0);
    h.get_by_label("Blink").click();
    h.run_steps(2);
    let blink = shown(&h);
    for name in ["eye_r_upper", "eye_l_upper"] {
        let k = vertex(&h, name);
        let dy = (blink[k].y - neutral[k].y) * mm;
        assert!(dy < -3.0, "{name} moved {dy:.1} mm in a blink");
    }

    // Reset: the neutral face, exactly.
    h.get_by_label("Reset").click();
    h.run_steps(2);
    assert!(h.state().ui.expressions.is_empty());
    assert_eq!(shown(&h), neutral);
    assert_eq!(h.state().history.version, version);
}

#[test]
fn dragging_the_jaw_open_slider_moves_the_head_during_the_drag() {
    let dir = scratch("expression-slider");
    let mut h = app(Some(example()), &dir);
    let neutral = shown(&h);
    let chin = vertex(&h, "chin");
    h.get_by_label("Expressions (53)").click();
    h.run_steps(2);
    h.get_by_label("Jaw (4)").click();
    h.run_steps(2);
    let slider = h.get_by_role_and_label(Role::Slider, "jawOpen").rect();
    let from = slider.left_center() + egui::vec2(1.0, 0.0);
    h.hover_at(from);
    h.step();
    h.drag_at(from);
    h.step();
    // Each step of the drag lowers the chin further, before the button is let go.
    let mut last = 0.0;
    for i in 1..=4 {
        h.hover_at(from + egui::vec2(slider.width() * 0.2 * i as f32, 0.0));
        h.run_steps(2);
        let dy = (shown(&h)[chin].y - neutral[chin].y) * mm(&h);
        assert!(
            dy < last - 1.0,
            "step {i}: the chin at {dy:.1} mm, before {last:.1}"
        );
        last = dy;
    }
    h.drop_at(from + egui::vec2(slider.width() * 0.8, 0.0));
    h.run_steps(2);
    assert!(
        !h.state().history.can_undo(),
        "the slider made an undo step"
    );
    assert!(!h.state().dirty());
}
