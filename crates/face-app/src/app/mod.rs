//! The app: the document and its history, what is derived from it (the
//! adaptation, residuals, the 3D frame), and the one place where commands
//! from the UI are applied.
mod command;
mod derived;
mod files;
mod found;
mod handle;
mod marks;
mod photo_load;
mod recovery;
mod skin;
mod ui;

pub use command::{CloseChoice, Command, Leaving, Pick};
pub use derived::Derived;
pub use files::command_for;
pub use found::Offer;
pub use photo_load::Found;
pub use skin::{TextureMade, VIEW_SIDE};

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use egui::Pos2;
use face_core::adapt::Adaptation;
use face_core::camera::View;
use face_core::io::definition::LoadedModel;
use face_core::io::output::shipped_head;

use crate::document::{Document, Mark, slot};
use crate::edit::{Group, History};
use crate::photo_view::PhotoState;
use crate::project::Settings;
use crate::viewport::{self, Orbit};
use crate::wireframe::Edges;
use recovery::Recovery;

/// How the app starts.
#[derive(Clone, Debug, Default)]
pub struct Options {
    /// Files to open, in order: a project or views file, or photos (the
    /// first for the front view, the second for the profile).
    pub open: Vec<PathBuf>,
    /// The folder where unsaved work is kept, one file per session
    /// (default: the user's state directory).
    pub recovery: Option<PathBuf>,
    /// Find the points of a newly opened photo automatically (face_detect)
    /// where its view has none yet.
    pub detect: bool,
}

/// A line in the status bar.
#[derive(Clone, Debug)]
pub struct Message {
    /// The text.
    pub text: String,
    /// An error (shown red, kept until the next message or for a minute).
    pub error: bool,
    /// When it was said (other messages fade from the status bar).
    pub at: Instant,
}

/// Transient UI state: nothing here is saved or undone.
#[derive(Default)]
pub struct UiState {
    /// Zoom and pan of each photo.
    pub photos: [PhotoState; 2],
    /// The 3D view's camera.
    pub orbit: Orbit,
    /// The 3D view shows the head with the texture from the photos.
    pub textured: bool,
    /// The 3D view's expression weights, one per expression of the model
    /// in its order (missing ones, and an empty list, are zero): the head
    /// is shown posed; the document, the project and the export are not.
    pub expressions: Vec<f32>,
    /// The selected point.
    pub selected: Option<(View, String)>,
    /// The unsaved-changes dialog is open, asked before this.
    pub leaving: Option<Leaving>,
    /// Closing was confirmed.
    pub close_ok: bool,
    /// The window title last sent.
    pub title: String,
    /// The typed-path prompt, while open.
    pub prompt: Option<PathPrompt>,
    /// No native file dialog could open: ask by typed paths.
    pub no_dialog: bool,
    /// The folder of the last file opened or written.
    pub last_dir: Option<PathBuf>,
    /// Which side panels are open.
    pub panels: PanelsOpen,
    /// Where the head was last exported, and whose: the default name of
    /// files then ([`FaceApp::default_path`]), which a new front photo or
    /// project changes.
    pub exported: Option<(PathBuf, PathBuf)>,
    /// Done once the save the unsaved-changes dialog asked for is (where
    /// the typed-path prompt asks where to save).
    pub after_save: Option<Leaving>,
    /// The points each view's last detection placed, with how sure it was
    /// of each (a point the user has moved since no longer matches).
    pub found: [BTreeMap<String, face_detect::Found>; 2],
    /// Per view, what was found in each photo it has shown, for an undo or
    /// redo that brings that photo back.
    pub found_by_photo: [BTreeMap<Option<PathBuf>, BTreeMap<String, face_detect::Found>>; 2],
    /// Points found in a view that has points of the user's: they wait
    /// for "replace?" to be answered.
    pub replace: Option<Offer>,
}

/// Which side panels are open (each can be collapsed to give the photos room).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PanelsOpen {
    /// The points and camera panel.
    pub left: bool,
    /// The 3D view and residuals panel.
    pub right: bool,
}

impl Default for PanelsOpen {
    fn default() -> Self {
        PanelsOpen {
            left: true,
            right: true,
        }
    }
}

/// A file asked for by a typed path.
#[derive(Clone, Debug)]
pub struct PathPrompt {
    /// What the file is for.
    pub pick: Pick,
    /// The path typed so far.
    pub text: String,
    /// Why the prompt is shown instead of a dialog.
    pub note: Option<String>,
    /// Which prompt this is (each opened gets a new number).
    pub serial: u64,
}

/// The faceadapt desktop app.
pub struct FaceApp {
    /// The document and its history.
    pub history: History,
    /// Saved with the project.
    pub settings: Settings,
    /// Derived from the document.
    pub derived: Derived,
    /// Transient UI state.
    pub ui: UiState,
    /// The status bar.
    pub messages: Vec<Message>,
    model: Arc<LoadedModel>,
    edges: Edges,
    project: Option<PathBuf>,
    /// The project or views file last opened.
    opened: Option<PathBuf>,
    /// The document as the project file holds it (None: it holds other
    /// work, e.g. restored work not saved yet).
    saved: Option<Document>,
    /// Every photo loaded, by path.
    textures: HashMap<PathBuf, photo_load::Photo>,
    /// Per view: the photo being read, if one is.
    loads: [Option<photo_load::PhotoLoad>; 2],
    recovery: Recovery,
    /// Unsaved work of an earlier session offered for restoring, and its file.
    recovered: Option<(PathBuf, crate::project::Project)>,
    autosaved: Autosaved,
    gpu: bool,
    next_group: u64,
    /// Whether a newly opened photo's points are found automatically.
    detect: bool,
    /// The UI's context: work done off the UI thread wakes it when done.
    ctx: egui::Context,
}

/// The last write of the recovery file.
struct Autosaved {
    /// The document version written.
    version: u64,
    /// When.
    at: Instant,
}

impl Autosaved {
    fn new(version: u64) -> Autosaved {
        Autosaved {
            version,
            at: Instant::now(),
        }
    }
}

/// Unsaved work is written this often at most.
const AUTOSAVE_EVERY: Duration = Duration::from_secs(2);

impl FaceApp {
    /// Builds the app (eframe calls this once, with the window's wgpu state).
    pub fn new(cc: &eframe::CreationContext<'_>, options: Options) -> FaceApp {
        let model = match shipped_head() {
            Ok(m) => Arc::new(m),
            Err(e) => panic!("the shipped head does not load: {e}"),
        };
        let gpu = cc.wgpu_render_state.is_some();
        if let Some(rs) = &cc.wgpu_render_state {
            viewport::Renderer::install(rs, &model.model.mesh.triangles);
        }
        let dir = options
            .recovery
            .clone()
            .unwrap_or_else(recovery::default_dir);
        let recovery = Recovery::new(&dir);
        let mut app = FaceApp {
            history: History::default(),
            settings: Settings::default(),
            derived: Derived::default(),
            ui: UiState::default(),
            messages: Vec::new(),
            edges: Edges::new(&model.model.mesh.triangles),
            model,
            project: None,
            opened: None,
            saved: Some(Document::default()),
            textures: HashMap::new(),
            loads: Default::default(),
            recovery,
            recovered: None,
            autosaved: Autosaved::new(0),
            gpu,
            next_group: 1,
            detect: options.detect,
            ctx: cc.egui_ctx.clone(),
        };
        app.offer_recovery();
        for path in options.open {
            app.run(&cc.egui_ctx, Command::Open(path));
        }
        app
    }

    /// The document.
    pub fn document(&self) -> &Document {
        &self.history.doc
    }

    /// Whether there are changes not saved to the project file.
    pub fn dirty(&self) -> bool {
        self.saved.as_ref() != Some(&self.history.doc)
    }

    /// The current adaptation, if the marks allow one.
    pub fn adaptation(&self) -> Option<&Adaptation> {
        self.derived.result.as_ref().and_then(|r| r.as_ref().ok())
    }

    /// Where a mark was drawn on the screen in the last frame.
    pub fn mark_on_screen(&self, view: View, name: &str) -> Option<Pos2> {
        match self.history.doc.marks[slot(view)].get(name)? {
            Mark::At(p) => self.ui.photos[slot(view)].to_screen(*p),
            Mark::Hidden => None,
        }
    }

    /// The last error shown, if the last message is one.
    pub fn last_error(&self) -> Option<&str> {
        self.messages
            .last()
            .filter(|m| m.error)
            .map(|m| m.text.as_str())
    }

    /// The project file, if there is one.
    pub fn project_path(&self) -> Option<&Path> {
        self.project.as_deref()
    }

    /// "name *" of the project (untitled where there is no project file; the
    /// star marks unsaved changes).
    pub fn title(&self) -> String {
        let name = match (&self.project, &self.opened) {
            (Some(p), _) => p.file_name().map(|n| n.to_string_lossy().into_owned()),
            // A views file: not a project, so Save asks where.
            (None, Some(v)) => v
                .file_name()
                .map(|n| format!("{} (views, not saved as a project)", n.to_string_lossy())),
            (None, None) => None,
        }
        .unwrap_or_else(|| "untitled".into());
        format!("{name}{}", if self.dirty() { " *" } else { "" })
    }

    /// Whether a view's photo is loaded (shown).
    pub fn photo_loaded(&self, view: View) -> bool {
        self.history.doc.photos[slot(view)]
            .as_ref()
            .is_some_and(|p| self.textures.contains_key(p))
    }

    /// What the offered unsaved work is: its project or photos, its points
    /// and when it was written.
    pub fn recovery_offer(&self) -> Option<String> {
        let (path, p) = self.recovered.as_ref()?;
        let name = |f: &Path| {
            f.file_name()
                .map_or(String::new(), |n| n.to_string_lossy().into_owned())
        };
        let what = match &p.recovers {
            Some(project) => name(project),
            None => {
                let photos: Vec<String> = p.doc.photos.iter().flatten().map(|f| name(f)).collect();
                if photos.is_empty() {
                    "no photos".into()
                } else {
                    photos.join(", ")
                }
            }
        };
        let points: usize = p.doc.marks.iter().map(|m| m.len()).sum();
        let age = path
            .metadata()
            .and_then(|m| m.modified())
            .ok()
            .and_then(|t| t.elapsed().ok())
            .map_or(String::new(), |d| match d.as_secs() {
                s if s < 120 => format!(", {s} s ago"),
                s if s < 7200 => format!(", {} min ago", s / 60),
                s => format!(", {} h ago", s / 3600),
            });
        Some(format!("{what}: {points} points{age}"))
    }

    /// Whether unsaved work from an earlier session waits to be restored.
    pub fn has_recovery(&self) -> bool {
        self.recovered.is_some()
    }

    /// The model the app adapts.
    pub fn model(&self) -> &LoadedModel {
        &self.model
    }

    fn say(&mut self, text: impl Into<String>, error: bool) {
        self.messages.push(Message {
            text: text.into(),
            error,
            at: Instant::now(),
        });
        if self.messages.len() > 50 {
            self.messages.remove(0);
        }
    }

    /// Offers the next earlier session's unsaved work, if any.
    fn offer_recovery(&mut self) {
        let (next, errors) = self.recovery.next();
        for e in errors {
            self.say(e, true);
        }
        if next.is_some() {
            self.say(
                "Unsaved work from an earlier session was found: Restore or Discard it (top bar).",
                false,
            );
        }
        self.recovered = next;
    }

    /// This session's recovery file (written while there is unsaved work).
    pub fn recovery_file(&self) -> &Path {
        &self.recovery.own
    }

    /// A new undo group for one action made of several edits.
    fn action(&mut self) -> Group {
        self.next_group += 1;
        Group::Action(self.next_group)
    }
}
