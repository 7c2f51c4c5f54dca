//! The typed-path prompt: asks for a file where no native dialog opens
//! (no desktop portal, no zenity), starting from the last folder or the
//! default file.
use std::path::PathBuf;

use egui::{Color32, Key, RichText};

use crate::app::{Command, PathPrompt, Pick};

fn title(pick: Pick) -> String {
    match pick {
        Pick::Open => "Open a project, views file or photo".into(),
        Pick::Photo(view) => format!("Open the {view} photo"),
        Pick::SaveAs => "Save the project as".into(),
        Pick::ExportMesh => "Export the head (.glb or .obj)".into(),
        Pick::ExportReport => "Export the report".into(),
        Pick::ExportViews => "Export the views for face-cli".into(),
    }
}

/// The prompt's window; the path typed (Enter or OK), or closing it.
pub fn prompt_ui(ctx: &egui::Context, prompt: &PathPrompt) -> Vec<Command> {
    let mut out = Vec::new();
    let mut text = prompt.text.clone();
    egui::Window::new(title(prompt.pick))
        .id(egui::Id::unique("path prompt"))
        .collapsible(false)
        .resizable(false)
        .anchor(egui::Align2::CENTER_CENTER, egui::Vec2::ZERO)
        .show(ctx, |ui| {
            if let Some(note) = &prompt.note {
                ui.label(RichText::new(note).color(Color32::from_rgb(240, 190, 40)));
            }
            ui.label("Path:");
            // A field of its own per prompt: its cursor starts at the end.
            let shown = egui::TextEdit::singleline(&mut text)
                .id_salt(("path prompt field", prompt.serial))
                .desired_width(460.0)
                .show(ui);
            let field = shown.response;
            if !field.has_focus() && !field.lost_focus() {
                field.request_focus();
                let mut state = shown.state;
                let end = egui::text::CCursor::new(text.chars().count());
                state
                    .cursor
                    .set_char_range(Some(egui::text::CCursorRange::one(end)));
                state.store(ctx, field.id);
            }
            let enter = field.lost_focus() && ui.input(|i| i.key_pressed(Key::Enter));
            ui.horizontal(|ui| {
                let ok = ui.add_enabled(!text.trim().is_empty(), egui::Button::new("OK"));
                if (ok.clicked() || enter) && !text.trim().is_empty() {
                    out.push(Command::PromptAnswer(PathBuf::from(text.trim())));
                }
                if ui.button("Cancel").clicked() || ui.input(|i| i.key_pressed(Key::Escape)) {
                    out.push(Command::ClosePrompt);
                }
            });
        });
    // The text first: typed in the same frame as Enter, it is what the
    // prompt shows again if the answer fails.
    if text != prompt.text {
        out.insert(0, Command::PromptText(text));
    }
    out
}
