//! The one place where commands change the app.

use super::files::{command_for, is_photo};
use super::photo_load::Purpose;
use super::{CloseChoice, Command, FaceApp, Leaving, Pick};
use crate::document::{Document, Mark, slot};
use crate::edit::{Edit, Group};

impl FaceApp {
    /// Applies one command: the only place the app's state changes.
    pub fn run(&mut self, ctx: &egui::Context, command: Command) {
        match command {
            Command::DragTo { view, name, to } => {
                let group = Group::Drag(self.next_group);
                self.history
                    .apply(Edit::Move { view, name, to }, Some(group));
            }
            Command::Camera(mut c) => {
                // A new unit keeps every length's true size: the baseline
                // and the known length are converted.
                let old = self.history.doc.camera.units;
                if c.units != old {
                    let k = old.metres() / c.units.metres();
                    c.baseline *= k;
                    let mut setup = self.history.doc.estimate.clone();
                    if let Some(l) = &mut setup.known_length {
                        l.length *= k;
                        self.history
                            .apply(Edit::Estimate(setup), Some(Group::Camera));
                    }
                }
                self.history.apply(Edit::Camera(c), Some(Group::Camera));
            }
            Command::Mode(m) => self.history.apply(Edit::Mode(m), Some(Group::Camera)),
            Command::Estimate(e) => self.history.apply(Edit::Estimate(e), Some(Group::Camera)),
            Command::MoveMarks {
                view,
                marks,
                scaling,
            } => {
                let group = if scaling {
                    Group::Scale(view)
                } else {
                    Group::Drag(self.next_group)
                };
                self.history
                    .apply(Edit::MoveMany { view, marks }, Some(group));
            }
            Command::DragEar { view, to } => {
                let group = Group::Drag(self.next_group);
                let mut landmarks = self.history.doc.landmarks[slot(view)].clone();
                for l in &mut landmarks {
                    l.px = to;
                }
                self.history
                    .apply(Edit::Landmarks { view, landmarks }, Some(group));
            }
            Command::EndDrag => {
                self.history.end_group();
                self.next_group += 1;
            }
            Command::Place { view, name, to } => {
                self.history.apply(
                    Edit::Move {
                        view,
                        name: name.clone(),
                        to,
                    },
                    None,
                );
                self.ui.selected = Some((view, name));
            }
            Command::Nudge(dx, dy) => {
                if let Some((view, name)) = self.ui.selected.clone()
                    && let Some(Mark::At(p)) = self.history.doc.marks[slot(view)].get(&name)
                {
                    let to = p + nalgebra::Vector2::new(dx, dy);
                    let group = Group::Nudge(view, name.clone());
                    self.history
                        .apply(Edit::Move { view, name, to }, Some(group));
                }
            }
            Command::RemoveSelected => {
                if let Some((view, name)) = self.ui.selected.clone() {
                    self.history.apply(Edit::Remove { view, name }, None);
                }
            }
            Command::HideSelected => {
                if let Some((view, name)) = self.ui.selected.clone() {
                    self.history.apply(Edit::Hide { view, name }, None);
                }
            }
            Command::LayoutMissing(view) => self.place_missing(view),
            Command::FindPoints(view) => self.find_points(ctx, view),
            Command::ReplaceFound(yes) => self.answer_replace(yes),
            Command::Anchor { view, to } => self.anchor(view, to),
            Command::Select(s) => self.ui.selected = s,
            Command::Undo => {
                let before = self.history.doc.photos.clone();
                if !self.history.undo() {
                    self.say("Nothing to undo.", false);
                }
                self.recall_found(&before);
                self.forget_unplaced_selection();
            }
            Command::Redo => {
                let before = self.history.doc.photos.clone();
                if !self.history.redo() {
                    self.say("Nothing to redo.", false);
                }
                self.recall_found(&before);
                self.forget_unplaced_selection();
            }
            // Opening a project or views file over unsaved work asks first.
            Command::Open(path) if self.dirty() && !is_photo(&path) => {
                self.ui.leaving = Some(Leaving::Open(path));
            }
            Command::Open(path) => self.open(ctx, &path),
            Command::New if self.dirty() => self.ui.leaving = Some(Leaving::New),
            Command::New => self.start_new(),
            Command::OpenPhoto(view, path) => self.open_photo(ctx, view, &path),
            Command::Pick(pick) => self.pick(ctx, pick),
            Command::Prompt(pick) => self.prompt(pick, None),
            Command::ClosePrompt => {
                self.ui.prompt = None;
                self.ui.after_save = None;
            }
            Command::PromptText(text) => {
                if let Some(p) = &mut self.ui.prompt {
                    p.text = text;
                }
            }
            Command::PromptAnswer(path) => {
                let Some(mut prompt) = self.ui.prompt.take() else {
                    return;
                };
                let said = self.messages.len();
                self.run(ctx, command_for(prompt.pick, path.clone()));
                // A photo being read: the prompt comes back if it fails.
                if let Some(load) = self
                    .loads
                    .iter_mut()
                    .flatten()
                    .find(|l| l.purpose == Purpose::Open && l.path == path)
                {
                    load.prompt = Some(prompt);
                    return;
                }
                // Saved as the unsaved-changes dialog asked: now go on.
                if !self.dirty()
                    && let Some(leaving) = self.ui.after_save.take()
                {
                    return self.leave(ctx, leaving);
                }
                // Failed: the prompt stays, saying why.
                if self.messages.len() > said
                    && let Some(e) = self.last_error()
                {
                    prompt.note = Some(e.to_string());
                    self.ui.prompt = Some(prompt);
                }
            }
            Command::Save => match self.project.clone() {
                Some(path) => self.save(&path),
                None => self.run(ctx, Command::Pick(Pick::SaveAs)),
            },
            Command::SaveAs(path) => self.save(&path),
            Command::ExportMesh(path) => self.export_mesh(&path),
            Command::ExportDefault => self.export_mesh(&self.default_path(Pick::ExportMesh)),
            Command::ExportReport(path) => self.export_report(&path),
            Command::ExportViews(path) => {
                let text = crate::project::views_file_json(&self.history.doc, &path);
                self.write(&path, text.as_bytes(), "views");
            }
            Command::Settings(s) => self.settings = s,
            Command::Orbit(o) => self.ui.orbit = o,
            Command::Expressions(mut weights) => {
                // All zero is the neutral face, as no weights.
                if weights.iter().all(|&w| w == 0.0) {
                    weights.clear();
                }
                self.ui.expressions = weights;
            }
            Command::Panels(p) => self.ui.panels = p,
            Command::Texture(on) => self.ui.textured = on,
            Command::Quit => ctx.send_viewport_cmd(egui::ViewportCommand::Close),
            Command::Restore => {
                if let Some((path, p)) = self.recovered.take() {
                    self.reset(p.doc, true);
                    self.project = p.recovers;
                    self.settings = p.settings;
                    self.fresh_views();
                    self.load_photos(ctx);
                    // Kept in this session's own file from now on.
                    self.recovery.forget(&path);
                    self.autosave_now();
                    self.say("Restored the unsaved work.", false);
                    self.offer_recovery();
                }
            }
            Command::DiscardRecovery => {
                if let Some((path, _)) = self.recovered.take() {
                    self.recovery.forget(&path);
                    self.say("Discarded the unsaved work of the earlier session.", false);
                    self.offer_recovery();
                }
            }
            Command::Close(choice) => {
                let leaving = self.ui.leaving.take().unwrap_or(Leaving::Close);
                let go = match choice {
                    CloseChoice::Save => {
                        self.run(ctx, Command::Save);
                        // Asked where by the typed-path prompt: goes on once saved.
                        if self.dirty() && self.ui.prompt.is_some() {
                            self.ui.after_save = Some(leaving.clone());
                        }
                        !self.dirty()
                    }
                    CloseChoice::Discard => true,
                    CloseChoice::Cancel => false,
                };
                if go {
                    self.leave(ctx, leaving);
                }
            }
        }
    }
}

impl FaceApp {
    /// Closes the window, or opens the file, that the unsaved changes were
    /// kept or given up for.
    fn leave(&mut self, ctx: &egui::Context, leaving: Leaving) {
        match leaving {
            Leaving::Close => {
                self.ui.close_ok = true;
                let _ = std::fs::remove_file(&self.recovery.own);
                ctx.send_viewport_cmd(egui::ViewportCommand::Close);
            }
            Leaving::Open(path) => self.open(ctx, &path),
            Leaving::New => self.start_new(),
        }
    }

    /// A new person: no photos, no points, no project file (the view's
    /// settings stay).
    fn start_new(&mut self) {
        self.reset(Document::default(), false);
        self.project = None;
        self.opened = None;
        self.fresh_views();
        self.say("A new person: open their front and profile photos.", false);
    }

    /// An undo or redo may take the selected point away: then nothing is selected.
    fn forget_unplaced_selection(&mut self) {
        if let Some((view, name)) = &self.ui.selected
            && !self.history.doc.marks[slot(*view)].contains_key(name)
        {
            self.ui.selected = None;
        }
    }
}
