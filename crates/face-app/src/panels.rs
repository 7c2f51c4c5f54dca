//! The panels around the photos. Each returns the commands it wants run;
//! none changes the app itself.
use egui::{Color32, Key, KeyboardShortcut, Modifiers, RichText, Sense};
use face_core::adapt::PartOutcome;
use face_core::camera::{ProfileSide, View};
use face_core::io::views::Units;

use crate::app::{CloseChoice, Command, FaceApp, Leaving, Pick};
use crate::document::{CameraMode, EstimateSetup, Mark, VIEWS, slot};
use crate::initial_marks::expected;
use crate::photo_view::{SUSPECT, residual_colour};
use crate::project::Shown;
use crate::viewport::{Callback, Orbit};
use face_core::adapt::SUSPECT_WEIGHT;
use face_core::calibrate::KnownLength;

/// Keyboard shortcuts: undo / redo, save, open, and the selected point.
pub fn shortcuts(ctx: &egui::Context, selected: bool) -> Vec<Command> {
    let mut out = Vec::new();
    let redo = KeyboardShortcut::new(Modifiers::COMMAND | Modifiers::SHIFT, Key::Z);
    let redo_y = KeyboardShortcut::new(Modifiers::COMMAND, Key::Y);
    let undo = KeyboardShortcut::new(Modifiers::COMMAND, Key::Z);
    let save = KeyboardShortcut::new(Modifiers::COMMAND, Key::S);
    let open = KeyboardShortcut::new(Modifiers::COMMAND, Key::O);
    let new = KeyboardShortcut::new(Modifiers::COMMAND, Key::N);
    let export_as = KeyboardShortcut::new(Modifiers::COMMAND | Modifiers::SHIFT, Key::E);
    let export = KeyboardShortcut::new(Modifiers::COMMAND, Key::E);
    let typing = ctx.memory(|m| m.focused().is_some());
    ctx.input_mut(|i| {
        if i.consume_shortcut(&redo) || i.consume_shortcut(&redo_y) {
            out.push(Command::Redo);
        }
        if i.consume_shortcut(&undo) {
            out.push(Command::Undo);
        }
        if i.consume_shortcut(&save) {
            out.push(Command::Save);
        }
        if i.consume_shortcut(&open) {
            out.push(Command::Pick(Pick::Open));
        }
        if i.consume_shortcut(&new) {
            out.push(Command::New);
        }
        if i.consume_shortcut(&export_as) {
            out.push(Command::Pick(Pick::ExportMesh));
        }
        if i.consume_shortcut(&export) {
            out.push(Command::ExportDefault);
        }
        if selected && !typing {
            let step = if i.modifiers.shift { 10.0 } else { 1.0 };
            for (key, dx, dy) in [
                (Key::ArrowLeft, -step, 0.0),
                (Key::ArrowRight, step, 0.0),
                (Key::ArrowUp, 0.0, -step),
                (Key::ArrowDown, 0.0, step),
            ] {
                if i.key_pressed(key) {
                    out.push(Command::Nudge(dx, dy));
                }
            }
            if i.key_pressed(Key::Delete) || i.key_pressed(Key::Backspace) {
                out.push(Command::RemoveSelected);
            }
            if i.key_pressed(Key::H) {
                out.push(Command::HideSelected);
            }
            if i.key_pressed(Key::Escape) {
                out.push(Command::Select(None));
            }
        }
    });
    out
}

/// The menu bar, and the recovery banner under it.
pub fn menu_ui(ui: &mut egui::Ui, app: &FaceApp) -> Vec<Command> {
    let mut out = Vec::new();
    egui::Panel::top("menu").show(ui, |ui| {
        egui::MenuBar::new().ui(ui, |ui| {
            ui.menu_button("File", |ui| {
                let ready = app.adaptation().is_some();
                let why = crate::guide::no_head_reason(app);
                let item = |ui: &mut egui::Ui, text: &str, c: Command, enabled: bool| {
                    let r = ui.add_enabled(enabled, egui::Button::new(text));
                    if r.on_disabled_hover_text(&why).clicked() {
                        Some(c)
                    } else {
                        None
                    }
                };
                let mut wants = vec![
                    item(ui, "New person  (Ctrl+N)", Command::New, true),
                    item(
                        ui,
                        "Open project, views or photo…  (Ctrl+O)",
                        Command::Pick(Pick::Open),
                        true,
                    ),
                    item(
                        ui,
                        "Open front photo…",
                        Command::Pick(Pick::Photo(View::Front)),
                        true,
                    ),
                    item(
                        ui,
                        "Open profile photo…",
                        Command::Pick(Pick::Photo(View::Profile)),
                        true,
                    ),
                    item(ui, "Open a typed path…", Command::Prompt(Pick::Open), true),
                ];
                ui.separator();
                wants.push(item(ui, "Save  (Ctrl+S)", Command::Save, true));
                wants.push(item(ui, "Save as…", Command::Pick(Pick::SaveAs), true));
                ui.separator();
                wants.push(crate::guide::export_button(ui, app));
                wants.push(item(
                    ui,
                    "Export head as… (GLB / OBJ)  (Ctrl+Shift+E)",
                    Command::Pick(Pick::ExportMesh),
                    ready,
                ));
                wants.push(item(
                    ui,
                    "Export report…",
                    Command::Pick(Pick::ExportReport),
                    ready,
                ));
                wants.push(item(
                    ui,
                    "Export views for face-cli…",
                    Command::Pick(Pick::ExportViews),
                    true,
                ));
                if !ready {
                    ui.label(RichText::new(&why).small().weak());
                }
                ui.separator();
                wants.push(item(ui, "Quit  (Ctrl+Q)", Command::Quit, true));
                out.extend(wants.into_iter().flatten());
            });
            ui.menu_button("Edit", |ui| {
                if ui
                    .add_enabled(app.history.can_undo(), egui::Button::new("Undo  (Ctrl+Z)"))
                    .clicked()
                {
                    out.push(Command::Undo);
                }
                if ui
                    .add_enabled(
                        app.history.can_redo(),
                        egui::Button::new("Redo  (Ctrl+Shift+Z)"),
                    )
                    .clicked()
                {
                    out.push(Command::Redo);
                }
            });
            ui.menu_button("View", |ui| {
                let mut open = app.ui.panels;
                ui.checkbox(&mut open.left, "Points and camera panel");
                ui.checkbox(&mut open.right, "3D view panel");
                if open != app.ui.panels {
                    out.push(Command::Panels(open));
                }
            });
            ui.menu_button("Help", |ui| {
                ui.set_max_width(520.0);
                for line in crate::guide::HELP {
                    ui.label(*line);
                }
            });
            ui.separator();
            let mut s = app.settings;
            ui.selectable_value(&mut s.stage, Shown::Rigid, "Rigid")
                .on_hover_text("the generic head, turned, moved and scaled onto the points");
            ui.selectable_value(&mut s.stage, Shown::Prior, "Prior")
                .on_hover_text("the head's own shape modes fitted to the points");
            ui.selectable_value(&mut s.stage, Shown::Full, "Non-rigid")
                .on_hover_text("the prior, then each face part and the border");
            ui.checkbox(&mut s.wireframe, "Wireframe");
            ui.checkbox(&mut s.names, "Names");
            if s != app.settings {
                out.push(Command::Settings(s));
            }
            ui.separator();
            ui.label(app.title());
        });
    });
    if app.has_recovery() {
        egui::Panel::top("recovery").show(ui, |ui| {
            ui.horizontal(|ui| {
                ui.label(
                    RichText::new(format!(
                        "Unsaved work from an earlier session was kept ({}).",
                        app.recovery_offer().unwrap_or_default()
                    ))
                    .color(Color32::YELLOW),
                );
                if ui.button("Restore").clicked() {
                    out.push(Command::Restore);
                }
                if ui
                    .button("Discard")
                    .on_hover_text("Deletes that session's recovery file")
                    .clicked()
                {
                    out.push(Command::DiscardRecovery);
                }
            });
        });
    }
    out
}

/// How long a message that is not an error stays in the status bar.
const MESSAGE_FOR: std::time::Duration = std::time::Duration::from_secs(10);

/// How long an error stays there, beside a message said after it (kept
/// for good, it outlived what it was about: a newcomer's trial found an old
/// error still shown after a success that says nothing; gone with the
/// message after it, a failed detection of one photo went within ten
/// seconds when the other photo's points came).
const ERROR_FOR: std::time::Duration = std::time::Duration::from_secs(60);

/// The status line: the adaptation's state and the last message (one
/// line, so the photos above never move; a message too long for it ends in
/// "…" and shows whole under the pointer).
pub fn status_ui(ui: &mut egui::Ui, app: &FaceApp) {
    egui::Panel::bottom("status").show(ui, |ui| {
        ui.horizontal(|ui| {
            match &app.derived.result {
                Some(Ok(a)) => {
                    ui.label(format!(
                        "adapted in {:.1} ms · {} points · rigid rms {:.2} {}",
                        app.derived.adapt_ms,
                        a.points.len(),
                        a.rigid.rms,
                        app.document().camera.units.name()
                    ));
                    if let Some(Ok(e)) = &app.derived.estimate
                        && e.seen != [true, true]
                    {
                        ui.label(
                            RichText::new("· one photo: the depth is a guess")
                                .color(Color32::from_rgb(230, 170, 60)),
                        );
                    }
                    if let Some(p) = &a.prior {
                        let limit = face_core::prior::typical_max(p.weights.len());
                        ui.label(format!(
                            "· face {:.1} SD from the average (typical up to {limit:.1})",
                            p.mahalanobis
                        ))
                        .on_hover_text("the Mahalanobis norm of the identity prior's weights");
                    }
                    let behind = app.derived.left_behind.iter().map(|s| s.len()).sum();
                    for (n, what) in [
                        (app.derived.suspect.len(), "probably misplaced"),
                        (behind, "left behind by your corrections in the other photo"),
                    ] {
                        if n > 0 {
                            let s = if n == 1 { "" } else { "s" };
                            let text = format!("· {n} point{s} {what} (ringed)");
                            ui.label(RichText::new(text).color(SUSPECT));
                        }
                    }
                }
                // Before the points are laid out, the steps say what to do.
                Some(Err(_)) | None if crate::guide::step(app) < crate::guide::Step::Correct => {
                    ui.label(RichText::new(crate::guide::no_head_reason(app)).weak());
                }
                Some(Err(e)) => {
                    ui.label(RichText::new(format!("not adapted: {e}")).color(Color32::LIGHT_RED));
                }
                None => {}
            }
            // The last message; and an error said just before it, which a
            // success arriving at once (the other photo of two) would hide.
            let last = app
                .messages
                .last()
                .map(|m| (m, if m.error { ERROR_FOR } else { MESSAGE_FOR }));
            let hidden_error = last.filter(|(m, _)| !m.error).and_then(|_| {
                let earlier = &app.messages[..app.messages.len() - 1];
                earlier
                    .iter()
                    .rev()
                    .find(|m| m.error)
                    .map(|m| (m, ERROR_FOR))
            });
            for (m, shown_for) in hidden_error.into_iter().chain(last) {
                let Some(left) = shown_for.checked_sub(m.at.elapsed()) else {
                    continue;
                };
                // Gone when its time is up, whether or not the pointer moves.
                ui.ctx().request_repaint_after(left);
                ui.separator();
                let colour = if m.error {
                    Color32::LIGHT_RED
                } else {
                    ui.visuals().text_color()
                };
                // Cut with "…" where too long; egui shows it whole under the
                // pointer.
                ui.add(egui::Label::new(RichText::new(&m.text).color(colour)).truncate());
            }
        });
    });
}

/// The camera, and the features per view.
pub fn marks_ui(ui: &mut egui::Ui, app: &FaceApp) -> Vec<Command> {
    let mut out = Vec::new();
    // Resizable, not growing with its content (that would move the photos
    // under the pointer); by default the photos keep at least 300 px each.
    let window = ui.ctx().content_rect().width();
    let (left, _) = panel_sizes(window);
    let mut open = app.ui.panels;
    egui::Panel::left("features")
        .resizable(true)
        .default_size(left)
        .size_range(160.0..=panel_limits(window).0)
        .show_collapsible(ui, &mut open.left, |ui| {
            // Text wraps at the panel's width; only what cannot wrap (the
            // camera's number fields) scrolls sideways in a narrow panel.
            let width = ui.available_width();
            egui::ScrollArea::both().show(ui, |ui| {
                ui.set_max_width(width);
                out.extend(crate::guide::steps_ui(ui, app));
                ui.separator();
                let doc = app.document();
                let model = &app.model().model;
                let camera = match &doc.mode {
                    CameraMode::Estimate => "Camera: estimated from the marks",
                    CameraMode::Pair => "Camera: orthogonal pair",
                    CameraMode::Calibrated(_) => "Camera: calibrated pair",
                };
                egui::CollapsingHeader::new(camera)
                    .id_salt("camera")
                    .default_open(true)
                    .show(ui, |ui| out.extend(camera_ui(ui, app)));
                for view in VIEWS {
                    let k = slot(view);
                    // The list waits for the anchors: until then it is names only.
                    if doc.marks[k].is_empty() || app.next_anchor(view).is_some() {
                        let text = match app.loading_text(view) {
                            Some(loading) => format!("{view}: {loading}"),
                            None => {
                                format!("{view}: the points appear once its anchors are clicked")
                            }
                        };
                        ui.label(RichText::new(text).weak());
                        if doc.photos[k].is_some() {
                            out.extend(find_points_button(ui, app, view));
                        }
                        continue;
                    }
                    let wanted: Vec<usize> = expected(model, view, doc.camera.side).collect();
                    let placed = wanted
                        .iter()
                        .filter(|&&i| {
                            matches!(doc.marks[k].get(&model.features[i].name), Some(Mark::At(_)))
                        })
                        .count();
                    egui::CollapsingHeader::new(format!(
                        "{view}: {placed} of {} placed",
                        wanted.len()
                    ))
                    .id_salt(k)
                    .default_open(true)
                    .show(ui, |ui| {
                        ui.horizontal(|ui| {
                            if ui
                                .button("Place missing")
                                .on_hover_text("from the head's projection")
                                .clicked()
                            {
                                out.push(Command::LayoutMissing(view));
                            }
                            out.extend(find_points_button(ui, app, view));
                        });
                        for &i in &wanted {
                            let name = &model.features[i].name;
                            let mark = doc.marks[k].get(name);
                            let residual = app.derived.residual_px[k].get(name).copied();
                            let (filled, tip) = match mark {
                                Some(Mark::At(_)) => (true, "placed"),
                                Some(Mark::Hidden) => (false, "not visible in this photo"),
                                None => (false, "not placed: select, then click on the photo"),
                            };
                            let colour = if mark.is_some_and(|m| matches!(m, Mark::At(_))) {
                                residual_colour(
                                    residual,
                                    app.derived.mark_sd_px[k].get(name).copied(),
                                )
                            } else {
                                Color32::GRAY
                            };
                            let is_selected =
                                app.ui.selected.as_ref() == Some(&(view, name.clone()));
                            ui.horizontal(|ui| {
                                let (r, painter) =
                                    ui.allocate_painter(egui::vec2(10.0, 10.0), Sense::hover());
                                if filled {
                                    painter.circle_filled(r.rect.center(), 4.0, colour);
                                } else if mark.is_some() {
                                    painter.line_segment(
                                        [r.rect.left_center(), r.rect.right_center()],
                                        egui::Stroke::new(1.5, colour),
                                    );
                                } else {
                                    painter.circle_stroke(
                                        r.rect.center(),
                                        4.0,
                                        egui::Stroke::new(1.0, colour),
                                    );
                                }
                                let r = ui.selectable_label(is_selected, name).on_hover_text(tip);
                                if r.clicked() {
                                    out.push(Command::Select(Some((view, name.clone()))));
                                }
                            });
                        }
                    });
                }
                if let Some((view, name)) = &app.ui.selected {
                    ui.separator();
                    ui.label(format!("selected: {name} ({view})"));
                    ui.horizontal(|ui| {
                        if ui.button("Not visible").on_hover_text("H").clicked() {
                            out.push(Command::HideSelected);
                        }
                        if ui.button("Remove").on_hover_text("Delete").clicked() {
                            out.push(Command::RemoveSelected);
                        }
                    });
                    ui.small("Arrow keys nudge by 1 px (Shift: 10 px).");
                }
            });
        });
    if open != app.ui.panels {
        out.push(Command::Panels(open));
    }
    out
}

/// The default widths of the left and right panels in a window this wide:
/// what is left beside two photos of 300 px, the left panel first (up to
/// 300 px), the 3D view the rest (up to 360 px).
fn panel_sizes(window: f32) -> (f32, f32) {
    let spare = (window - 2.0 * 300.0 - 40.0).max(0.0);
    let left = (0.55 * spare).clamp(160.0, 300.0);
    (left, (spare - left).clamp(140.0, 360.0))
}

/// The widest the left and right panels may be in a window this wide, so
/// that a window made narrower keeps each photo at least 160 px wide (down
/// to the panels' own least widths): the left up to 45 % of what is left
/// beside the photos (at most 520 px), the right the rest (at most 700 px).
fn panel_limits(window: f32) -> (f32, f32) {
    let beside = window - 2.0 * 160.0 - 20.0;
    let left = (0.45 * beside).clamp(160.0, 520.0);
    (left, (beside - left).clamp(140.0, 700.0))
}

fn camera_ui(ui: &mut egui::Ui, app: &FaceApp) -> Vec<Command> {
    let doc = app.document();
    let mut out = Vec::new();
    let mut mode = doc.mode.clone();
    ui.horizontal_wrapped(|ui| {
        ui.selectable_value(&mut mode, CameraMode::Estimate, "Estimate")
            .on_hover_text("Both cameras from the marks: any two photos (phone photos)");
        ui.selectable_value(&mut mode, CameraMode::Pair, "Orthogonal pair")
            .on_hover_text("The paper's rig of eq. (1): focal length, baseline, principal points");
        if let CameraMode::Calibrated(rig) = &doc.mode {
            ui.selectable_value(&mut mode, CameraMode::Calibrated(*rig), "Calibrated pair")
                .on_hover_text("The two cameras as the views file gives them");
        }
    });
    if mode != doc.mode {
        out.push(Command::Mode(mode.clone()));
        out.push(Command::EndDrag);
    }
    let mut ended = false;
    let old = doc.camera;
    let mut c = old;
    if mode == CameraMode::Estimate {
        let mut setup = doc.estimate.clone();
        ended |= estimate_ui(ui, app, &mut setup);
        if setup != doc.estimate {
            out.push(Command::Estimate(setup));
        }
    }
    egui::Grid::new("camera").num_columns(2).show(ui, |ui| {
        if mode == CameraMode::Pair {
            let l = ui.label("focal length (px)");
            let r = ui.add(
                egui::DragValue::new(&mut c.focal_px)
                    .range(1.0..=1e6)
                    .speed(5.0),
            );
            ended |= r.labelled_by(l.id).drag_stopped();
            ui.end_row();
            let l = ui.label(format!("baseline ({})", c.units.name()));
            let r = ui.add(
                egui::DragValue::new(&mut c.baseline)
                    .range(1e-3..=1e6)
                    .speed(0.5),
            );
            ended |= r.labelled_by(l.id).drag_stopped();
            ui.end_row();
        }
        let l = ui.label("units");
        egui::ComboBox::from_id_salt("units")
            .selected_text(c.units.name())
            .show_ui(ui, |ui| {
                for u in [Units::Mm, Units::Cm, Units::M] {
                    ui.selectable_value(&mut c.units, u, u.name());
                }
            })
            .response
            .labelled_by(l.id);
        ui.end_row();
        if mode == CameraMode::Pair {
            for (k, view) in VIEWS.into_iter().enumerate() {
                let l = ui.label(format!("{view} centre (px)"));
                ui.horizontal(|ui| {
                    for v in &mut c.principal_px[k] {
                        let r = ui.add(egui::DragValue::new(v).speed(1.0));
                        ended |= r.labelled_by(l.id).drag_stopped();
                    }
                });
                ui.end_row();
            }
        }
        ui.label("profile shows");
        ui.horizontal(|ui| {
            ui.selectable_value(&mut c.side, ProfileSide::Right, "right side");
            ui.selectable_value(&mut c.side, ProfileSide::Left, "left side");
        });
        ui.end_row();
    });
    if let CameraMode::Calibrated(rig) = &mode {
        for view in VIEWS {
            let cam = rig.camera(view);
            ui.label(format!(
                "{view}: f {:.0} x {:.0} px, centre ({:.0}, {:.0})",
                cam.fx, cam.fy, cam.cx, cam.cy
            ));
        }
        ui.small(
            "As the views file gives them; choose Estimate or Orthogonal pair to change them.",
        );
    }
    if mode == CameraMode::Pair && ui.button("Defaults from the photos").clicked() {
        c = crate::document::default_camera(doc.sizes);
    }
    ended |= c.units != old.units;
    if c != old {
        out.push(Command::Camera(c));
    }
    if ended {
        out.push(Command::EndDrag);
    }
    out
}

/// The EXIF focal lengths of the document's photos, where they have one.
fn exif_guesses(doc: &crate::document::Document) -> [Option<f64>; 2] {
    std::array::from_fn(|k| {
        let path = doc.photos[k].as_deref()?;
        face_core::io::exif::focal_from_exif(path, doc.size(VIEWS[k])).map(|f| f.focal_px)
    })
}

/// The estimate's settings and results; returns whether a drag of a
/// number (or a click) ended.
fn estimate_ui(ui: &mut egui::Ui, app: &FaceApp, setup: &mut EstimateSetup) -> bool {
    let mut ended = false;
    let doc = app.document();
    let units = doc.camera.units;
    let estimate = app.derived.estimate.as_ref();
    let ok = estimate.and_then(|e| e.as_ref().ok());
    for (k, view) in VIEWS.into_iter().enumerate() {
        ui.horizontal(|ui| {
            let l = ui.label(format!("{view} focal"));
            let mut guessed = setup.focal_px[k].is_some();
            if ui
                .checkbox(&mut guessed, "guess")
                .on_hover_text(
                    "A focal length in px to start from (the photo's EXIF, or typed); off: from the marks alone",
                )
                .changed()
            {
                setup.focal_px[k] = guessed.then(|| {
                    exif_guesses(doc)[k]
                        .or(ok.map(|e| e.cameras[k].focal_px))
                        .unwrap_or_else(|| {
                            // The image diagonal: a 43 mm lens.
                            let [w, h] = doc.size(view);
                            (w as f64).hypot(h as f64)
                        })
                });
                setup.locked[k] &= guessed;
                ended = true;
            }
            if let Some(f) = &mut setup.focal_px[k] {
                let r = ui.add(
                    egui::DragValue::new(f)
                        .range(1.0..=1e6)
                        .speed(5.0)
                        .suffix(" px"),
                );
                ended |= r.labelled_by(l.id).drag_stopped();
                if ui
                    .checkbox(&mut setup.locked[k], "lock")
                    .on_hover_text("Hold the focal length at this value")
                    .changed()
                {
                    ended = true;
                }
            }
        });
        if ok.is_some_and(|e| !e.seen[k]) {
            ui.label(RichText::new(format!("no {view} points: not measured")).weak());
        } else if let Some(e) = ok {
            let c = &e.cameras[k];
            let focal = if setup.locked[k] && setup.focal_px[k].is_some() {
                format!("{:.0} px (locked)", c.focal_px)
            } else {
                format!("{:.0} ± {:.0} px", c.focal_px, c.focal_sd_px)
            };
            ui.add(
                egui::Label::new(
                    RichText::new(format!(
                        "{focal} ({:.0} mm lens), {:.1} ± {:.1} {} away, rms {:.1} px",
                        face_core::io::exif::lens_mm_of_focal(c.focal_px, doc.size(view)),
                        c.distance,
                        c.distance_sd,
                        units.name(),
                        c.rms_px
                    ))
                    .weak(),
                )
                .wrap(),
            );
        }
    }
    let l = ui
        .checkbox(
            &mut setup.use_known_length,
            "known length (measured on the face)",
        )
        .on_hover_text("A distance on the face you measured: the head gets its true size");
    if l.changed() {
        if setup.known_length.is_none() {
            // The outer eye corners of an average adult: about 9 cm.
            setup.known_length = Some(KnownLength {
                between: ["eye_r_outer".into(), "eye_l_outer".into()],
                length: 0.09 / units.metres(),
            });
        }
        ended = true;
    }
    if let Some(k) = setup
        .known_length
        .as_mut()
        .filter(|_| setup.use_known_length)
    {
        let model = &app.model().model;
        for (i, what) in ["from", "to"].into_iter().enumerate() {
            ui.horizontal(|ui| {
                ui.label(what);
                let other = k.between[1 - i].clone();
                egui::ComboBox::from_id_salt(("known length", what))
                    .selected_text(k.between[i].clone())
                    .show_ui(ui, |ui| {
                        for f in model.features.iter().filter(|f| f.name != other) {
                            if ui
                                .selectable_label(k.between[i] == f.name, &f.name)
                                .clicked()
                            {
                                k.between[i] = f.name.clone();
                                ended = true;
                            }
                        }
                    })
                    .response
                    .labelled_by(l.id);
                if i == 1 {
                    let r = ui.add(
                        egui::DragValue::new(&mut k.length)
                            .range(1e-3..=1e6)
                            .speed(0.01)
                            .suffix(format!(" {}", units.name())),
                    );
                    ended |= r.labelled_by(l.id).drag_stopped();
                }
            });
        }
    }
    match estimate {
        Some(Ok(e)) => {
            ui.add(
                egui::Label::new(format!(
                    "{} · {:.1} ms",
                    e.summary(),
                    app.derived.estimate_ms
                ))
                .wrap(),
            );
            for w in &e.warnings {
                ui.add(
                    egui::Label::new(
                        RichText::new(w.to_string()).color(Color32::from_rgb(230, 170, 60)),
                    )
                    .wrap(),
                );
            }
        }
        Some(Err(e)) => {
            ui.add(egui::Label::new(RichText::new(e).color(Color32::from_rgb(230, 90, 80))).wrap());
        }
        None => {
            if let Some(Err(why)) = &app.derived.result {
                ui.add(egui::Label::new(RichText::new(why).weak()).wrap());
            }
        }
    }
    ended
}

/// The 3D view, the residual table and the parts.
pub fn result_ui(ui: &mut egui::Ui, app: &FaceApp, gpu: bool) -> Vec<Command> {
    let mut out = Vec::new();
    let window = ui.ctx().content_rect().width();
    let (_, right) = panel_sizes(window);
    let mut open = app.ui.panels;
    egui::Panel::right("result")
        .resizable(true)
        .default_size(right)
        .size_range(140.0..=panel_limits(window).1)
        .show_collapsible(ui, &mut open.right, |ui| {
            out.extend(view_3d_ui(ui, app, gpu));
            ui.separator();
            egui::ScrollArea::both().show(ui, |ui| {
                out.extend(crate::expressions::expressions_ui(ui, app));
                residuals_ui(ui, app);
                ui.separator();
                parts_ui(ui, app);
            });
        });
    if open != app.ui.panels {
        out.push(Command::Panels(open));
    }
    out
}

fn view_3d_id() -> egui::Id {
    egui::Id::unique("faceadapt 3D view")
}

/// Where the 3D view was drawn in the last frame.
pub fn view_3d_rect(ctx: &egui::Context) -> Option<egui::Rect> {
    ctx.data(|d| d.get_temp(view_3d_id()))
}

fn view_3d_ui(ui: &mut egui::Ui, app: &FaceApp, gpu: bool) -> Vec<Command> {
    let mut out = Vec::new();
    let mut orbit = app.ui.orbit;
    let side = match app.document().camera.side {
        ProfileSide::Right => -std::f32::consts::FRAC_PI_2,
        ProfileSide::Left => std::f32::consts::FRAC_PI_2,
    };
    ui.horizontal_wrapped(|ui| {
        ui.label("3D view:");
        if ui.button("Front").clicked() {
            orbit = Orbit {
                yaw: 0.0,
                pitch: 0.0,
                ..orbit
            };
        }
        if ui.button("Side").clicked() {
            orbit = Orbit {
                yaw: side,
                pitch: 0.0,
                ..orbit
            };
        }
        out.extend(texture_toggle_ui(ui, app));
        // Whole, on the next row where it does not fit beside the buttons.
        ui.add(
            egui::Label::new(RichText::new("drag: orbit · wheel: zoom").small())
                .wrap_mode(egui::TextWrapMode::Extend),
        );
    });
    let w = ui.available_width();
    let (rect, mut response) = ui.allocate_exact_size(egui::vec2(w, w * 1.1), Sense::drag());
    if app.ui.expressions.iter().any(|&w| w != 0.0) {
        response = response.on_hover_text(
            "Posed by the expressions below; the dots are the points the head was fitted to, on the neutral face.",
        );
    }
    ui.ctx().data_mut(|d| d.insert_temp(view_3d_id(), rect));
    if response.dragged() {
        let d = response.drag_delta();
        orbit.yaw -= d.x * 0.01;
        orbit.pitch = (orbit.pitch + d.y * 0.01).clamp(-1.5, 1.5);
    }
    if response.hovered() {
        let scroll = ui.input(|i| i.smooth_scroll_delta.y);
        orbit.distance = (orbit.distance * (-scroll * 0.002).exp()).clamp(1.2, 20.0);
    }
    match (&app.derived.frame, gpu) {
        (Some(shown), true) => {
            let (frame, centre, radius) = (&shown.frame, &shown.centre, &shown.radius);
            let ppp = ui.ctx().pixels_per_point();
            let callback = Callback {
                frame: frame.clone(),
                skin: app.view_skin().cloned(),
                view_proj: orbit.view_proj(*centre, *radius, rect.width() / rect.height()),
                light: glam::Vec3::new(orbit.yaw.sin() - 0.4, 0.8, orbit.yaw.cos()),
                size_px: [
                    (rect.width() * ppp).round() as u32,
                    (rect.height() * ppp).round() as u32,
                ],
            };
            let view_proj = callback.view_proj;
            ui.painter()
                .add(egui_wgpu::Callback::new_paint_callback(rect, callback));
            let eye = orbit.eye(*centre, *radius);
            points_3d_ui(ui, app, frame, view_proj, eye, rect);
            if app.ui.textured {
                texturing_ui(ui, app, rect);
            }
        }
        (_, gpu) => {
            ui.painter().rect_filled(rect, 0.0, Color32::from_gray(30));
            let text = if gpu {
                "no adapted head yet"
            } else {
                "the 3D view needs the wgpu renderer"
            };
            ui.painter().text(
                rect.center(),
                egui::Align2::CENTER_CENTER,
                text,
                egui::FontId::proportional(14.0),
                Color32::GRAY,
            );
        }
    }
    // The orbit is transient view state: set directly, not through the history.
    if orbit != app.ui.orbit {
        out.push(Command::Orbit(orbit));
    }
    out
}

/// The "Texture" toggle of the 3D view: the head with the skin from the
/// photos, or grey; disabled, saying why, where there is nothing to take
/// a texture from.
fn texture_toggle_ui(ui: &mut egui::Ui, app: &FaceApp) -> Option<Command> {
    let unavailable = app.texture_unavailable();
    let mut on = app.ui.textured;
    let side = crate::app::VIEW_SIDE;
    let mut hover = format!(
        "The head with the skin from the photos, as the export textures it ({side} x {side} texels here; made again once the head settles)."
    );
    let skin = app.view_texture_made();
    if let Some(ms) = skin.made_ms {
        hover += &format!("\nThe last texture took {:.2} s.", ms / 1e3);
    }
    for w in skin.warnings {
        hover += &format!("\n{w}");
    }
    // A check box, as the top bar's Wireframe and Names.
    let response = ui
        .add_enabled(
            unavailable.is_none(),
            egui::Checkbox::new(&mut on, "Texture"),
        )
        .on_hover_text(hover)
        .on_disabled_hover_text(unavailable.unwrap_or_default());
    response.changed().then_some(Command::Texture(on))
}

/// In the 3D view's top left corner: "texturing…" with a spinner while
/// its texture is made (the last one made stays shown), or why there is
/// none.
fn texturing_ui(ui: &egui::Ui, app: &FaceApp, rect: egui::Rect) {
    let at = rect.left_top() + egui::vec2(8.0, 8.0);
    let font = egui::FontId::proportional(12.0);
    if app.texturing() {
        let spinner = egui::Rect::from_min_size(at, egui::vec2(14.0, 14.0));
        egui::Spinner::new().size(14.0).paint_at(ui, spinner);
        ui.painter().text(
            spinner.right_center() + egui::vec2(6.0, 0.0),
            egui::Align2::LEFT_CENTER,
            "texturing…",
            font,
            Color32::from_gray(200),
        );
    } else if app.view_skin().is_none()
        && let Some(why) = app.view_texture_made().warnings.last()
    {
        let galley = ui.painter().layout(
            why.clone(),
            font,
            Color32::from_rgb(255, 140, 120),
            rect.width() - 16.0,
        );
        ui.painter().galley(at, galley, Color32::PLACEHOLDER);
    }
}

/// The 3D points the head was fitted to, over the 3D view, coloured by the
/// distance of their node after the shown stage (green < 1 mm, amber < 3 mm,
/// red); a point whose node faces away from the camera is left out.
fn points_3d_ui(
    ui: &egui::Ui,
    app: &FaceApp,
    frame: &crate::viewport::Frame,
    view_proj: glam::Mat4,
    eye: glam::Vec3,
    rect: egui::Rect,
) {
    let Some(a) = app.adaptation() else {
        return;
    };
    let model = &app.model().model;
    let mm = app.document().camera.units.metres() * 1e3;
    let stage = app.settings.stage;
    let painter = ui.painter().with_clip_rect(rect);
    for (point, r) in a.points.iter().zip(&a.residuals) {
        let p = a.to_model_frame(&point.point_in_rig);
        let p = glam::Vec3::new(p.x as f32, p.y as f32, p.z as f32);
        let node = &frame.vertices[model.features[point.feature].vertex as usize];
        let normal = glam::Vec3::from(node.normal);
        if normal.dot(eye - glam::Vec3::from(node.position)) < 0.0 {
            continue;
        }
        let clip = view_proj * p.extend(1.0);
        if clip.w <= 0.0 {
            continue;
        }
        let ndc = clip.truncate() / clip.w;
        let at = rect.min
            + egui::vec2(
                (ndc.x + 1.0) / 2.0 * rect.width(),
                (1.0 - ndc.y) / 2.0 * rect.height(),
            );
        let e = shown_distance(stage, r) * mm;
        let colour = match e {
            e if e < 1.0 => Color32::from_rgb(70, 210, 90),
            e if e < 3.0 => Color32::from_rgb(240, 190, 40),
            _ => Color32::from_rgb(235, 70, 60),
        };
        painter.circle(at, 3.0, colour, egui::Stroke::new(1.0, Color32::BLACK));
    }
}

/// A feature's 3D distance from its node after the shown stage.
fn shown_distance(stage: Shown, r: &face_core::adapt::FeatureResidual) -> f64 {
    match stage {
        Shown::Rigid => r.rigid,
        Shown::Prior => r.prior.unwrap_or(r.rigid),
        Shown::Full => r.full,
    }
}

fn residuals_ui(ui: &mut egui::Ui, app: &FaceApp) {
    ui.heading("Residuals");
    let Some(a) = app.adaptation() else {
        ui.label("no adapted head yet");
        return;
    };
    let model = &app.model().model;
    let units = app.document().camera.units.name();
    let stage = app.settings.stage;
    egui::Grid::new("residuals")
        .striped(true)
        .num_columns(4)
        .show(ui, |ui| {
            ui.strong("feature");
            ui.strong("front px");
            ui.strong("profile px");
            ui.strong(format!("3D {units}"));
            ui.end_row();
            for r in &a.residuals {
                let name = &model.features[r.feature].name;
                ui.label(name);
                for k in 0..2 {
                    match app.derived.residual_px[k].get(name) {
                        Some(&e) => ui.label(RichText::new(format!("{e:.2}")).color(
                            residual_colour(Some(e), app.derived.mark_sd_px[k].get(name).copied()),
                        )),
                        None => ui.label("–"),
                    };
                }
                let text = RichText::new(format!("{:.3}", shown_distance(stage, r)));
                match r.robust_weight {
                    Some(w) if w < SUSPECT_WEIGHT => {
                        let why = a
                            .warnings
                            .iter()
                            .find(|w| w.feature() == Some(name.as_str()))
                            .map_or_else(
                                || format!("probably misplaced (counts {:.0} %)", 100.0 * w),
                                ToString::to_string,
                            );
                        ui.label(text.color(SUSPECT)).on_hover_text(why)
                    }
                    _ => ui.label(text),
                };
                ui.end_row();
            }
        });
}

fn parts_ui(ui: &mut egui::Ui, app: &FaceApp) {
    ui.heading("Parts");
    let Some(a) = app.adaptation() else {
        return;
    };
    let model = &app.model().model;
    egui::Grid::new("parts")
        .striped(true)
        .num_columns(4)
        .show(ui, |ui| {
            ui.strong("part");
            ui.strong("rotation °");
            ui.strong("stretch x y z");
            ui.strong("rms before, after");
            ui.end_row();
            for (part, o) in model.parts.iter().zip(&a.parts) {
                ui.label(&part.name);
                match o {
                    PartOutcome::Fitted(f) => {
                        ui.label(format!("{:.1}", f.rotation_angle.to_degrees()));
                        ui.label(format!(
                            "{:.2} {:.2} {:.2}",
                            f.scale.x, f.scale.y, f.scale.z
                        ));
                        let clamped = if f.clamped.is_empty() {
                            String::new()
                        } else {
                            " (clamped)".into()
                        };
                        ui.label(format!("{:.3}, {:.3}{clamped}", f.rms_before, f.rms_after));
                    }
                    PartOutcome::Rigid { .. } => {
                        ui.label("–");
                        ui.label("–");
                        let why = o.reason().unwrap_or_default();
                        // Wrapped, not cut: the reason is what to do.
                        ui.add(
                            egui::Label::new(
                                RichText::new(format!("rigid: {why}")).color(Color32::YELLOW),
                            )
                            .wrap(),
                        );
                    }
                }
                ui.end_row();
            }
        });
}

/// "Find points": the view's points found in its photo again.
fn find_points_button(ui: &mut egui::Ui, app: &FaceApp, view: View) -> Option<Command> {
    let busy = app.loading(view).is_some();
    let tip = "find the face and its points in this photo (asks before replacing yours)";
    ui.add_enabled(!busy, egui::Button::new("Find points"))
        .on_hover_text(tip)
        .clicked()
        .then_some(Command::FindPoints(view))
}

/// "Replace your points with those found?"
pub fn replace_dialog(ctx: &egui::Context, app: &FaceApp) -> Vec<Command> {
    let mut out = Vec::new();
    let Some(crate::app::Offer {
        view,
        found,
        new_photo,
    }) = &app.ui.replace
    else {
        return out;
    };
    let modal = egui::Modal::new(egui::Id::unique("replace found points")).show(ctx, |ui| {
        ui.heading(format!("Replace your {view} points?"));
        ui.label(format!(
            "{} points were found in the {view} photo; {} of the points there are yours \
             (placed or moved by hand, or laid out from your anchors). Undo brings them back.",
            found.points.len(),
            app.own_marks(*view)
        ));
        if *new_photo {
            ui.label(
                "The photo is new: Keep mine keeps only your own points and takes the \
                 rest from the new photo; Replace takes all that were found, and your \
                 points that were not found go too (they were placed on the photo \
                 before it).",
            );
        }
        ui.horizontal(|ui| {
            if ui.button("Replace").clicked() {
                out.push(Command::ReplaceFound(true));
            }
            if ui.button("Keep mine").clicked() {
                out.push(Command::ReplaceFound(false));
            }
        });
    });
    // Escape keeps the user's points; a click beside the question (one
    // meant for the photo) leaves it asked: a newcomer's click had kept an
    // anchor of the photo before on the new one.
    let escape = ctx.input(|i| i.key_pressed(egui::Key::Escape));
    if modal.should_close() && escape && out.is_empty() {
        out.push(Command::ReplaceFound(false));
    }
    out
}

/// "Save changes before closing?", or before opening another file.
pub fn close_dialog(ctx: &egui::Context, leaving: &Leaving) -> Vec<Command> {
    let mut out = Vec::new();
    let modal = egui::Modal::new(egui::Id::unique("close")).show(ctx, |ui| {
        ui.heading(match leaving {
            Leaving::Close => "Save changes before closing?".to_string(),
            Leaving::Open(path) => format!(
                "Save changes before opening {}?",
                path.file_name()
                    .unwrap_or(path.as_os_str())
                    .to_string_lossy()
            ),
            Leaving::New => "Save changes before starting a new person?".to_string(),
        });
        ui.label("Your marks have changes that are not in the project file.");
        ui.horizontal(|ui| {
            if ui.button("Save").clicked() {
                out.push(Command::Close(CloseChoice::Save));
            }
            if ui.button("Don't save").clicked() {
                out.push(Command::Close(CloseChoice::Discard));
            }
            if ui.button("Cancel").clicked() {
                out.push(Command::Close(CloseChoice::Cancel));
            }
        });
    });
    // Escape or a click beside it stays.
    if modal.should_close() && out.is_empty() {
        out.push(Command::Close(CloseChoice::Cancel));
    }
    out
}
