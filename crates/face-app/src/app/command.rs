//! What the UI asks the app to do.
use std::path::PathBuf;

use face_core::camera::View;
use nalgebra::Point2;

use crate::document::{CameraMode, EstimateSetup};
use crate::project::Settings;
use crate::viewport::Orbit;

/// What the UI asks for. Only [`super::FaceApp::run`] changes the app's state.
#[derive(Clone, Debug)]
#[must_use]
pub enum Command {
    /// Move a point during a drag (the whole drag is one undo step).
    DragTo {
        /// The photo.
        view: View,
        /// The feature.
        name: String,
        /// Where, in image pixels.
        to: Point2<f64>,
    },
    /// Move several points of a view at once (Shift+drag moves, Shift+wheel
    /// scales); a drag, or a run of scalings, is one undo step.
    MoveMarks {
        /// The photo.
        view: View,
        /// Feature -> new pixel.
        marks: Vec<(String, Point2<f64>)>,
        /// From the wheel (else a drag).
        scaling: bool,
    },
    /// Move a view's ear (its one landmark) during a drag.
    DragEar {
        /// The photo.
        view: View,
        /// Where, in image pixels.
        to: Point2<f64>,
    },
    /// The drag ended.
    EndDrag,
    /// New camera settings (changes in one drag of a number are one undo step).
    Camera(face_core::io::views::PairCamera),
    /// A new way the cameras are known.
    Mode(CameraMode),
    /// New settings of the camera estimate.
    Estimate(EstimateSetup),
    /// Place a feature that was not placed.
    Place {
        /// The photo.
        view: View,
        /// The feature.
        name: String,
        /// Where, in image pixels.
        to: Point2<f64>,
    },
    /// Move the selected point by this many image pixels.
    Nudge(f64, f64),
    /// Unplace the selected point.
    RemoveSelected,
    /// Mark the selected point as not visible in its photo.
    HideSelected,
    /// Place a view's missing points from the head.
    LayoutMissing(View),
    /// Find a view's points in its photo again (asking before replacing
    /// the user's own).
    FindPoints(View),
    /// The answer to "replace your points with those found?".
    ReplaceFound(bool),
    /// Place the next anchor of a view (the last one lays out the rest).
    Anchor {
        /// The photo.
        view: View,
        /// Where, in image pixels.
        to: Point2<f64>,
    },
    /// Select a point (or nothing).
    Select(Option<(View, String)>),
    /// Undo.
    Undo,
    /// Redo.
    Redo,
    /// Open a project, views file or photo (by its contents' kind).
    Open(PathBuf),
    /// Open a photo for a view.
    OpenPhoto(View, PathBuf),
    /// Ask the user for a file, then do the matching command.
    Pick(Pick),
    /// Ask for a file by a typed path (where no file dialog opens).
    Prompt(Pick),
    /// Close the typed-path prompt.
    ClosePrompt,
    /// The typed-path prompt's answer.
    PromptAnswer(PathBuf),
    /// The text typed into the prompt so far.
    PromptText(String),
    /// Save to the project file (asks where if there is none).
    Save,
    /// Save to this project file.
    SaveAs(PathBuf),
    /// Export the adapted mesh (.glb or .obj).
    ExportMesh(PathBuf),
    /// Export the adapted mesh to its default path (beside the project).
    ExportDefault,
    /// Export the report (face-report/1).
    ExportReport(PathBuf),
    /// Export the views file (face-views/1), for `face-cli`.
    ExportViews(PathBuf),
    /// New settings.
    Settings(Settings),
    /// Restore the recovered work.
    Restore,
    /// Forget the recovered work.
    DiscardRecovery,
    /// Close the window (asks first where there are unsaved changes).
    Quit,
    /// Start a new person: no photos, no points (asks first where there
    /// are unsaved changes).
    New,
    /// Answer to "save changes before closing?" (or before opening
    /// another file, where that was asked).
    Close(CloseChoice),
    /// Move the 3D view's camera.
    Orbit(Orbit),
    /// Pose the 3D view's head: a weight per expression of the model, in
    /// its order (missing ones zero). A view setting: not undone, not
    /// saved, not exported.
    Expressions(Vec<f32>),
    /// Show the 3D view's head textured from the photos, or grey. A view
    /// setting: not undone, not saved.
    Texture(bool),
    /// Open or collapse the side panels.
    Panels(crate::app::PanelsOpen),
}

/// What a file dialog is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pick {
    /// A project or views file.
    Open,
    /// A photo for a view.
    Photo(View),
    /// A project file to save to.
    SaveAs,
    /// A mesh to export.
    ExportMesh,
    /// A report to export.
    ExportReport,
    /// A views file to export.
    ExportViews,
}

/// What unsaved changes are left for: the unsaved-changes dialog asks
/// first.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Leaving {
    /// Closing the window.
    Close,
    /// Opening this project or views file in their place.
    Open(PathBuf),
    /// Starting a new person.
    New,
}

/// The answer to closing with unsaved changes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CloseChoice {
    /// Save, then close.
    Save,
    /// Close without saving.
    Discard,
    /// Stay.
    Cancel,
}
