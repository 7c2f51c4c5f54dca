//! The eframe app: input, the panels and the two photos.
use std::path::PathBuf;

use egui::Color32;

use super::files::is_photo;
use super::{Command, FaceApp, Leaving};
use crate::document::{Mark, VIEWS, slot};
use crate::photo_view::{Overlay, photo_ui};
use crate::project::Shown;
use crate::wireframe::wireframe;

impl eframe::App for FaceApp {
    fn logic(&mut self, ctx: &egui::Context, _frame: &mut eframe::Frame) {
        self.poll_loads(ctx);
        // Files dropped on the window.
        let dropped: Vec<PathBuf> = ctx.input(|i| {
            i.raw
                .dropped_files
                .iter()
                .map(|f| f.path().to_path_buf())
                .collect()
        });
        let pointer = ctx.input(|i| i.pointer.hover_pos());
        for path in dropped {
            let on = VIEWS
                .into_iter()
                .find(|&v| pointer.is_some_and(|p| self.ui.photos[slot(v)].rect.contains(p)));
            let command = match on {
                Some(view) if is_photo(&path) => Command::OpenPhoto(view, path),
                _ => Command::Open(path),
            };
            self.run(ctx, command);
        }
        // Closing with unsaved changes asks first.
        if ctx.input(|i| i.viewport().close_requested()) && self.dirty() && !self.ui.close_ok {
            ctx.send_viewport_cmd(egui::ViewportCommand::CancelClose);
            self.ui.leaving = Some(Leaving::Close);
        }
        self.refresh();
        self.autosave();
        let title = format!("{} - faceadapt", self.title());
        if title != self.ui.title {
            ctx.send_viewport_cmd(egui::ViewportCommand::Title(title.clone()));
            self.ui.title = title;
        }
    }

    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        let mut commands = crate::panels::shortcuts(ui.ctx(), self.ui.selected.is_some());
        commands.extend(crate::panels::menu_ui(ui, self));
        crate::panels::status_ui(ui, self);
        commands.extend(crate::panels::marks_ui(ui, self));
        commands.extend(crate::panels::result_ui(ui, self, self.gpu));
        let frame = egui::Frame::NONE.fill(Color32::from_gray(12));
        egui::CentralPanel::no_frame().frame(frame).show(ui, |ui| {
            commands.extend(self.photos_ui(ui));
        });
        if let Some(prompt) = &self.ui.prompt {
            commands.extend(crate::file_prompt::prompt_ui(ui.ctx(), prompt));
        }
        commands.extend(crate::panels::replace_dialog(ui.ctx(), self));
        if let Some(leaving) = &self.ui.leaving {
            commands.extend(crate::panels::close_dialog(ui.ctx(), leaving));
        }
        let ctx = ui.ctx().clone();
        // What a command changes shows in the next frame, even with no input
        // to wake it (a prompt closed by a slow export stayed on screen until
        // the mouse moved).
        if !commands.is_empty() {
            ctx.request_repaint();
        }
        for c in commands {
            self.run(&ctx, c);
        }
        self.refresh();
    }
}

impl FaceApp {
    fn photos_ui(&mut self, ui: &mut egui::Ui) -> Vec<Command> {
        let mut out = Vec::new();
        let width = (ui.available_width() - 6.0) / 2.0;
        let height = ui.available_height();
        // Framed before either is drawn, so that both show the face at one
        // size. Not while the anchors are clicked: the view must not move
        // under the pointer.
        let rect = egui::Rect::from_min_size(egui::Pos2::ZERO, egui::vec2(width, height));
        let doc = &self.history.doc;
        let sizes = VIEWS.map(|v| doc.size(v));
        let anchors = VIEWS.map(|v| self.next_anchor(v));
        // The profile's ear: its one landmark, where its detection found it.
        let ear = match doc.landmarks[1].as_slice() {
            [ear] => Some(ear.px),
            _ => None,
        };
        // What a view frames: its marks, and the profile's ear with them
        // (a copy of the profile's marks only where there is an ear).
        let with_ear = ear.map(|ear| {
            let mut marks = doc.marks[1].clone();
            marks.insert("ear".into(), Mark::At(ear));
            marks
        });
        let marks = [&doc.marks[0], with_ear.as_ref().unwrap_or(&doc.marks[1])];
        let framed = VIEWS.map(|view| {
            let k = slot(view);
            let state = &mut self.ui.photos[k];
            state.show((doc.photos[k].clone(), doc.sizes[k]));
            anchors[k].is_none() && crate::photo_view::frame_marks(state, rect, sizes[k], marks[k])
        });
        crate::photo_view::match_framing(&mut self.ui.photos, rect, sizes, marks, framed);
        ui.horizontal(|ui| {
            for view in VIEWS {
                let k = slot(view);
                let size = sizes[k];
                let texture = self.history.doc.photos[k]
                    .as_ref()
                    .and_then(|p| self.textures.get(p))
                    .map(|p| p.texture.clone());
                let loading = self.loading_text(view);
                let anchoring = anchors[k];
                ui.allocate_ui(egui::vec2(width, height), |ui| {
                    let state = &mut self.ui.photos[k];
                    let doc = &self.history.doc;
                    // The mapping of this frame, for the wireframe.
                    let rect =
                        egui::Rect::from_min_size(ui.cursor().min, egui::vec2(width, height));
                    let (origin, scale) = crate::photo_view::mapping(state, rect, size);
                    let colour = match self.settings.stage {
                        Shown::Rigid => Color32::from_rgba_unmultiplied(120, 180, 255, 60),
                        Shown::Prior => Color32::from_rgba_unmultiplied(255, 220, 140, 60),
                        Shown::Full => Color32::from_rgba_unmultiplied(255, 255, 255, 55),
                    };
                    // Not on an empty view: a nominal camera's head there is
                    // no photo's, and the 3D view shows it.
                    let shows = doc.photos[k].is_some() || !doc.marks[k].is_empty();
                    let wire = self
                        .shown_vertices()
                        .filter(|_| self.settings.wireframe && shows)
                        .map(|vertices| {
                            wireframe(
                                self.derived
                                    .rig
                                    .unwrap_or_else(|| self.history.doc.camera.rig())
                                    .camera(view),
                                vertices,
                                &self.model.model.mesh.triangles,
                                &self.edges,
                                |x, y| origin + egui::vec2(x as f32, y as f32) * scale,
                                colour,
                                1.0,
                            )
                        });
                    let selected = self
                        .ui
                        .selected
                        .as_ref()
                        .filter(|(v, _)| *v == view)
                        .map(|(_, n)| n.as_str());
                    let overlay = Overlay {
                        texture: texture.as_ref(),
                        loading: loading.as_deref(),
                        size,
                        wireframe: wire,
                        residual_px: &self.derived.residual_px[k],
                        mark_sd_px: &self.derived.mark_sd_px[k],
                        node_px: &self.derived.node_px[k],
                        selected,
                        suspect: &self.derived.suspect,
                        left_behind: &self.derived.left_behind[k],
                        found: &self.ui.found[k],
                        names: self.settings.names,
                        anchor: anchoring,
                        ear: ear.filter(|_| view == face_core::camera::View::Profile),
                    };
                    out.extend(photo_ui(
                        ui,
                        view,
                        &self.history.doc.marks[k],
                        overlay,
                        &mut self.ui.photos[k],
                    ));
                });
            }
        });
        // Files dragged over the window: say what a drop does.
        if ui.ctx().input(|i| !i.raw.hovered_files.is_empty()) {
            let rect = ui.min_rect();
            let painter = ui.painter();
            painter.rect_filled(rect, 0.0, Color32::from_black_alpha(150));
            painter.text(
                rect.center(),
                egui::Align2::CENTER_CENTER,
                "Drop a photo on the front or the profile view,\nor a project or views file anywhere",
                egui::FontId::proportional(18.0),
                Color32::WHITE,
            );
        }
        out
    }
}
