//! The workflow, from two photos to an exported head: which step the user
//! is on, the steps panel, and the Help text.
use egui::{Color32, RichText};

use crate::app::{Command, FaceApp, Pick};
use crate::document::{VIEWS, slot};
use crate::initial_marks::anchors;

/// The steps, in order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Step {
    /// Open the front and the profile photo.
    OpenPhotos,
    /// Click each photo's anchors.
    Anchors,
    /// Correct the laid-out points until the head fits.
    Correct,
    /// Export the head.
    Export,
}

/// The step the user is on.
pub fn step(app: &FaceApp) -> Step {
    let doc = app.document();
    if doc.photos.iter().any(Option::is_none) {
        Step::OpenPhotos
    } else if VIEWS.into_iter().any(|v| app.next_anchor(v).is_some()) {
        Step::Anchors
    } else if app.adaptation().is_none() || app.exported().is_none() {
        Step::Correct
    } else {
        Step::Export
    }
}

/// The workflow and the controls, for the Help menu.
pub const HELP: &[&str] = &[
    "1. Open the two photos: the face from the front, and from one side (File, or drop them on the views).",
    "2. Click the anchors each photo asks for (front: both outer eye corners, then the chin; profile: nose tip, chin, then the eye's outer corner). Every other point is laid out from them.",
    "3. Drag the points that miss their feature. Colours: how far the head is from your point (green < 2 px, amber < 5, red beyond; for a point found automatically and not moved, the bounds grow with how far such points typically miss), not whether the point is on its feature; a magenta ring: probably misplaced. A found point you move is your correction: the head follows it however far (the detector's landmarks near it give way to it), and a found point of the same feature in the other photo that it then leaves behind gets a ring: move that one too. A point you placed yourself among only your own points can still be outvoted by them: a ring then says its neighbours are probably off too, move them as well.",
    "4. Export the head: the Export button of step 3 (Ctrl+E) beside the photos or project, or File > Export head as... (Ctrl+Shift+E): GLB or OBJ.",
    "Names: _r and _l are the subject's own right and left; in the front photo _l is on the image's right.",
    "",
    "Photos: wheel zooms, right or middle drag pans, double click frames the face.",
    "Drag a point to move it; click one to select it.",
    "Selected point: arrow keys nudge 1 px (Shift: 10 px), Delete unplaces it, H marks it not visible.",
    "Not placed yet: select it in the list, then click on the photo.",
    "Shift+drag moves all of a photo's points, Shift+wheel scales them about the pointer.",
    "Ctrl+Z undo, Ctrl+Shift+Z (or Ctrl+Y) redo, Ctrl+S save, Ctrl+O open, Ctrl+E export the head beside the project, Ctrl+Shift+E export it as.",
    "3D view: drag orbits, wheel zooms; dots are the 3D points (green < 1 mm from their node).",
];

/// The steps panel: each step, the one the user is on highlighted, with
/// what to do there.
pub fn steps_ui(ui: &mut egui::Ui, app: &FaceApp) -> Vec<Command> {
    let mut out = Vec::new();
    let now = step(app);
    let doc = app.document();
    let row = |ui: &mut egui::Ui, s: Step, text: &str| {
        let done = if s < now { "  (done)" } else { "" };
        let mut t = RichText::new(format!("{text}{done}"));
        if s == now {
            t = t.strong().color(Color32::from_rgb(120, 200, 255));
        } else if s > now {
            t = t.weak();
        }
        ui.label(t);
    };
    row(ui, Step::OpenPhotos, "1 Open the two photos");
    if now == Step::OpenPhotos && doc.photos.iter().any(Option::is_some) {
        // Points found automatically need no anchors clicked.
        let todo = match VIEWS.iter().any(|&v| app.next_anchor(v).is_some()) {
            true => "click its anchors",
            false => "check its points",
        };
        ui.label(format!(
            "With one photo you get a head whose depth is a guess (from the identity prior): \
             {todo}; open the other photo to measure the depth."
        ));
    }
    if now == Step::OpenPhotos && app.adaptation().is_some() {
        out.extend(export_button(ui, app));
    }
    if now == Step::OpenPhotos {
        ui.horizontal_wrapped(|ui| {
            for view in VIEWS {
                if doc.photos[slot(view)].is_none()
                    && ui.button(format!("Open {view} photo…")).clicked()
                {
                    out.push(Command::Pick(Pick::Photo(view)));
                }
            }
        });
    }
    row(ui, Step::Anchors, "2 Click the anchors");
    if now == Step::Anchors {
        for view in VIEWS {
            if let Some((name, how)) = app.next_anchor(view) {
                let all = anchors(view, doc.camera.side);
                let k = all.iter().position(|(a, _)| *a == name).unwrap_or(0);
                ui.label(format!("{view} ({}/{}): click {how}", k, all.len()));
            }
        }
    }
    row(ui, Step::Correct, "3 Correct the points, then export");
    if now == Step::Correct {
        ui.label(
            "Drag each point that misses its feature onto it: the head follows. The colours say \
             how well the head fits your points, not whether a point is on its feature: check \
             each against the photo.",
        );
        out.extend(export_button(ui, app));
    }
    row(ui, Step::Export, "4 Exported");
    if now == Step::Export {
        if let Some(path) = app.exported() {
            ui.label(format!(
                "Wrote {}. Correct more and export again as needed:",
                path.display()
            ));
        }
        out.extend(export_button(ui, app));
    }
    ui.label(
        RichText::new(
            "_r / _l: the subject's own right / left (in the front photo _l is on the image's right).",
        )
        .weak(),
    );
    out
}

/// "Export `<name>.glb`": one click, to the default path beside the project;
/// disabled, saying why, while there is no head.
pub fn export_button(ui: &mut egui::Ui, app: &FaceApp) -> Option<Command> {
    let path = app.default_path(Pick::ExportMesh);
    let name = path
        .file_name()
        .map_or("head.glb".into(), |n| n.to_string_lossy().into_owned());
    let ready = app.adaptation().is_some();
    let button = ui
        .add_enabled(ready, egui::Button::new(format!("Export {name}")))
        .on_hover_text(format!("{} (Ctrl+E)", path.display()))
        .on_disabled_hover_text(no_head_reason(app));
    button.clicked().then_some(Command::ExportMesh(path))
}

/// Why there is no head to export yet.
pub fn no_head_reason(app: &FaceApp) -> String {
    match step(app) {
        Step::OpenPhotos => "No head yet: open the two photos first.".into(),
        Step::Anchors => "No head yet: click the anchors on the photos first.".into(),
        _ => match &app.derived.result {
            Some(Err(e)) => format!("No head yet: {e}"),
            _ => "No head yet.".into(),
        },
    }
}
