//! The app: the document and its history, what is derived from it (the
//! adaptation, residuals, the 3D frame), and the one place where commands
//! from the UI are applied.
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use egui::{Color32, Pos2, TextureHandle};
use face_core::adapt::{AdaptOptions, Adaptation, SUSPECT_WEIGHT, adapt_with};
use face_core::calibrate::{
    CameraGuess, EstimateInput, EstimateOptions, RigEstimate, estimate_rig, reestimate,
};
use face_core::camera::View;
use face_core::camera::{ProfileSide, Rig};
use face_core::io::definition::LoadedModel;
use face_core::io::output::{Frame, MESH_EXTENSIONS, extension, shipped_head, write_mesh};
use face_core::io::report::Report;
use face_core::io::views::{Units, views_json};
use face_core::io::write::write_atomic;
use nalgebra::Point2;

use crate::document::{CameraMode, Document, EstimateSetup, Mark, VIEWS, default_camera, slot};
use crate::edit::{Edit, History};
use crate::layout::initial_marks;
use crate::photo::read_photo;
use crate::photo_view::{Overlay, PhotoState, photo_ui};
use crate::project::{Settings, Shown, project_json, read_project};
use crate::viewport::{self, Orbit};
use crate::wireframe::{Edges, wireframe};

/// How the app starts.
#[derive(Clone, Debug, Default)]
pub struct Options {
    /// Files to open, in order: a project or views file, or photos (the
    /// first for the front view, the second for the profile).
    pub open: Vec<PathBuf>,
    /// Where unsaved work is kept (default: the user's state directory).
    pub recovery: Option<PathBuf>,
}

/// What the UI asks for. Only [`FaceApp::run`] changes the app's state.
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
    /// Save to the project file (asks where if there is none).
    Save,
    /// Save to this project file.
    SaveAs(PathBuf),
    /// Export the adapted mesh (.glb or .obj).
    ExportMesh(PathBuf),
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
    /// Answer to "save changes before closing?".
    Close(CloseChoice),
    /// Move the 3D view's camera.
    Orbit(Orbit),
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

/// A line in the status bar.
#[derive(Clone, Debug)]
pub struct Message {
    /// The text.
    pub text: String,
    /// An error (shown red, kept until the next message).
    pub error: bool,
}

/// Derived from the document by the last adaptation.
#[derive(Default)]
pub struct Derived {
    /// `history.version` it was made from.
    version: Option<(u64, Shown)>,
    /// The adaptation, or why there is none.
    pub result: Option<Result<Adaptation, String>>,
    /// Per view: feature -> reprojection error in pixels of the shown mesh.
    pub residual_px: [BTreeMap<String, f64>; 2],
    /// Per view: feature -> the shown mesh's node in the photo.
    pub node_px: [BTreeMap<String, Point2<f64>>; 2],
    /// The 3D view's mesh, centre and radius (model frame).
    pub frame: Option<(Arc<viewport::Frame>, glam::Vec3, f32)>,
    /// Time of the last adaptation, milliseconds.
    pub adapt_ms: f64,
    /// Features the prior's robust loss distrusts (probably misplaced).
    pub suspect: std::collections::BTreeSet<String>,
    /// The cameras the adaptation ran on.
    pub rig: Option<Rig>,
    /// The camera estimate (in [`CameraMode::Estimate`]), or why there is none.
    pub estimate: Option<Result<RigEstimate, String>>,
    /// What the last estimate was made from, besides the marks: a warm
    /// start needs the same.
    estimate_key: Option<(EstimateSetup, [[u32; 2]; 2], Units, ProfileSide)>,
    /// Time of the last camera estimate, milliseconds.
    pub estimate_ms: f64,
}

/// Transient UI state: nothing here is saved or undone.
#[derive(Default)]
pub struct UiState {
    /// Zoom and pan of each photo.
    pub photos: [PhotoState; 2],
    /// The 3D view's camera.
    pub orbit: Orbit,
    /// The selected point.
    pub selected: Option<(View, String)>,
    /// The close dialog is open.
    pub confirm_close: bool,
    /// Closing was confirmed.
    pub close_ok: bool,
    /// The window title last sent.
    pub title: String,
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
    saved_version: u64,
    textures: HashMap<PathBuf, (TextureHandle, [u32; 2])>,
    recovery: PathBuf,
    recovered: Option<crate::project::Project>,
    autosaved: (u64, Instant),
    gpu: bool,
    next_group: u64,
}

/// The undo group of camera edits (see [`Command::Camera`]), the two below
/// it scalings of each view's points; drags count up from 1, nudges have
/// the top bit set.
const CAMERA_GROUP: u64 = (1 << 63) - 1;

/// Unsaved work is written this often at most.
const AUTOSAVE_EVERY: Duration = Duration::from_secs(2);

fn default_recovery() -> PathBuf {
    let base = std::env::var_os("XDG_STATE_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".local/state")))
        .unwrap_or_else(std::env::temp_dir);
    base.join("faceadapt/recovery.faceproj.json")
}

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
        let recovery = options.recovery.clone().unwrap_or_else(default_recovery);
        let recovered = recovery
            .exists()
            .then(|| read_project(&recovery).ok())
            .flatten();
        let mut app = FaceApp {
            history: History::default(),
            settings: Settings::default(),
            derived: Derived::default(),
            ui: UiState::default(),
            messages: Vec::new(),
            edges: Edges::new(&model.model.mesh.triangles),
            model,
            project: None,
            saved_version: 0,
            textures: HashMap::new(),
            recovery,
            recovered,
            autosaved: (0, Instant::now()),
            gpu,
            next_group: 1,
        };
        if app.recovered.is_some() {
            app.say(
                "Unsaved work from an earlier session was found: Restore or Discard it (top bar).",
                false,
            );
        }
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
        self.history.version != self.saved_version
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
        let name = self
            .project
            .as_ref()
            .and_then(|p| p.file_name())
            .map_or("untitled".to_string(), |n| n.to_string_lossy().into_owned());
        format!("{name}{}", if self.dirty() { " *" } else { "" })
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
        });
        if self.messages.len() > 50 {
            self.messages.remove(0);
        }
    }

    fn group(&mut self) -> u64 {
        self.next_group += 1;
        self.next_group
    }

    /// Applies one command: the only place the app's state changes.
    pub fn run(&mut self, ctx: &egui::Context, command: Command) {
        match command {
            Command::DragTo { view, name, to } => {
                let group = self.next_group;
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
                            .apply(Edit::Estimate(setup), Some(CAMERA_GROUP));
                    }
                }
                self.history.apply(Edit::Camera(c), Some(CAMERA_GROUP));
            }
            Command::Mode(m) => self.history.apply(Edit::Mode(m), Some(CAMERA_GROUP)),
            Command::Estimate(e) => self.history.apply(Edit::Estimate(e), Some(CAMERA_GROUP)),
            Command::MoveMarks {
                view,
                marks,
                scaling,
            } => {
                let group = if scaling {
                    CAMERA_GROUP - 1 - slot(view) as u64
                } else {
                    self.next_group
                };
                self.history
                    .apply(Edit::MoveMany { view, marks }, Some(group));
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
                    // A run of nudges of one point is one undo step.
                    let group = {
                        use std::hash::{Hash, Hasher};
                        let mut h = std::hash::DefaultHasher::new();
                        (slot(view), &name).hash(&mut h);
                        h.finish() | 1 << 63
                    };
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
            Command::LayoutMissing(view) => {
                let marks = self.initial_marks(view, self.history.doc.size(view));
                self.history.apply(Edit::Layout { view, marks }, None);
            }
            Command::Select(s) => self.ui.selected = s,
            Command::Undo => {
                if !self.history.undo() {
                    self.say("Nothing to undo.", false);
                }
            }
            Command::Redo => {
                if !self.history.redo() {
                    self.say("Nothing to redo.", false);
                }
            }
            Command::Open(path) => self.open(ctx, &path),
            Command::OpenPhoto(view, path) => self.open_photo(ctx, view, &path),
            Command::Pick(pick) => {
                if let Some(next) = pick_file(pick) {
                    self.run(ctx, next);
                }
            }
            Command::Save => match self.project.clone() {
                Some(path) => self.save(&path),
                None => self.run(ctx, Command::Pick(Pick::SaveAs)),
            },
            Command::SaveAs(path) => self.save(&path),
            Command::ExportMesh(path) => self.export_mesh(&path),
            Command::ExportReport(path) => self.export_report(&path),
            Command::ExportViews(path) => {
                let doc = &self.history.doc;
                let text = views_json(
                    &doc.spec(),
                    doc.camera.units,
                    doc.camera.side,
                    [&doc.placed(View::Front), &doc.placed(View::Profile)],
                    doc.sizes,
                    [None, None],
                );
                self.write(&path, text.as_bytes(), "views");
            }
            Command::Settings(s) => self.settings = s,
            Command::Orbit(o) => self.ui.orbit = o,
            Command::Restore => {
                if let Some(p) = self.recovered.take() {
                    self.reset(p.doc, true);
                    self.project = p.recovers;
                    self.settings = p.settings;
                    self.say("Restored the unsaved work.", false);
                }
            }
            Command::DiscardRecovery => {
                self.recovered = None;
                let _ = std::fs::remove_file(&self.recovery);
            }
            Command::Close(choice) => {
                self.ui.confirm_close = false;
                let close = match choice {
                    CloseChoice::Save => {
                        self.run(ctx, Command::Save);
                        !self.dirty()
                    }
                    CloseChoice::Discard => true,
                    CloseChoice::Cancel => false,
                };
                if close {
                    self.ui.close_ok = true;
                    let _ = std::fs::remove_file(&self.recovery);
                    ctx.send_viewport_cmd(egui::ViewportCommand::Close);
                }
            }
        }
    }

    fn open(&mut self, ctx: &egui::Context, path: &Path) {
        if is_photo(path) {
            let photos = &self.history.doc.photos;
            let view = if photos[0].is_none() || photos[1].is_some() {
                View::Front
            } else {
                View::Profile
            };
            return self.open_photo(ctx, view, path);
        }
        match read_project(path) {
            Ok(p) => {
                self.reset(p.doc, false);
                self.settings = p.settings;
                self.project = p.is_project.then(|| path.to_path_buf());
                self.ui.selected = None;
                self.ui.photos = Default::default();
                self.say(format!("Opened {}.", path.display()), false);
                for k in 0..2 {
                    if let Some(p) = self.history.doc.photos[k].clone()
                        && let Err(e) = self.texture(ctx, &p)
                    {
                        self.say(e, true);
                    }
                }
            }
            Err(e) => self.say(format!("Not opened: {e}"), true),
        }
    }

    /// A new history at `doc` (opening a file is not an undoable edit);
    /// `dirty`: it is not what the project file holds.
    fn reset(&mut self, doc: Document, dirty: bool) {
        self.history = History::new(doc);
        self.derived = Derived::default();
        self.saved_version = if dirty { u64::MAX } else { 0 };
        self.autosaved = (0, Instant::now());
    }

    fn open_photo(&mut self, ctx: &egui::Context, view: View, path: &Path) {
        let size = match self.texture(ctx, path) {
            Ok((_, size)) => size,
            Err(e) => return self.say(format!("Not opened: {e}"), true),
        };
        let k = slot(view);
        let group = self.group();
        let doc = &self.history.doc;
        let mut sizes = doc.sizes;
        sizes[k] = Some(size);
        if doc.camera == default_camera(doc.sizes) {
            self.history
                .apply(Edit::Camera(default_camera(sizes)), Some(group));
        }
        let layout = if self.history.doc.marks[k].is_empty() {
            self.initial_marks(view, size)
        } else {
            Vec::new()
        };
        self.history.apply(
            Edit::Photo {
                view,
                path: path.to_path_buf(),
                size,
                layout,
            },
            Some(group),
        );
        // An estimate starts from the photo's EXIF focal length.
        if let Some(f) = face_core::io::exif::focal_from_exif(path, size) {
            let mut setup = self.history.doc.estimate.clone();
            setup.focal_px[k] = Some(f.focal_px);
            setup.locked[k] = false;
            self.history.apply(Edit::Estimate(setup), Some(group));
        }
        self.history.end_group();
        self.ui.photos[k] = PhotoState::default();
        self.say(
            format!("Opened the {view} photo {}.", path.display()),
            false,
        );
    }

    fn initial_marks(&self, view: View, size: [u32; 2]) -> Vec<(String, Point2<f64>)> {
        let doc = &self.history.doc;
        let adapted = self.adaptation().zip(self.derived.rig.as_ref());
        initial_marks(&self.model, &doc.camera, view, size, adapted)
    }

    /// The texture of a photo, decoded once, and the photo's size. The
    /// texture is scaled down where the GPU's limit is below the photo's
    /// size; marks stay in the photo's own pixels.
    fn texture(
        &mut self,
        ctx: &egui::Context,
        path: &Path,
    ) -> Result<(TextureHandle, [u32; 2]), String> {
        if let Some(t) = self.textures.get(path) {
            return Ok(t.clone());
        }
        let mut img = read_photo(path)?;
        let size = [img.width(), img.height()];
        let limit = ctx.input(|i| i.max_texture_side).max(64) as u32;
        if size[0] > limit || size[1] > limit {
            let s = limit as f64 / size[0].max(size[1]) as f64;
            let (w, h) = ((size[0] as f64 * s) as u32, (size[1] as f64 * s) as u32);
            img = image::imageops::resize(
                &img,
                w.max(1),
                h.max(1),
                image::imageops::FilterType::Triangle,
            );
        }
        let pixels = [img.width() as usize, img.height() as usize];
        let image = egui::ColorImage::from_rgba_unmultiplied(pixels, img.as_raw());
        let t = ctx.load_texture(
            path.display().to_string(),
            image,
            egui::TextureOptions::LINEAR,
        );
        self.textures.insert(path.to_path_buf(), (t.clone(), size));
        Ok((t, size))
    }

    fn write(&mut self, path: &Path, bytes: &[u8], what: &str) -> bool {
        match write_atomic(path, bytes) {
            Ok(()) => {
                self.say(format!("Wrote the {what} {}.", path.display()), false);
                true
            }
            Err(e) => {
                self.say(format!("Not written: {e}"), true);
                false
            }
        }
    }

    fn save(&mut self, path: &Path) {
        let text = project_json(&self.history.doc, &self.settings, path, None);
        if self.write(path, text.as_bytes(), "project") {
            self.project = Some(path.to_path_buf());
            self.saved_version = self.history.version;
            let _ = std::fs::remove_file(&self.recovery);
        }
    }

    fn export_mesh(&mut self, path: &Path) {
        if !extension(path).is_some_and(|e| MESH_EXTENSIONS.contains(&e.as_str())) {
            return self.say(
                format!(
                    "Not written: {}: the file must end in .glb or .obj",
                    path.display()
                ),
                true,
            );
        }
        let Some(a) = self.adaptation() else {
            return self.say(
                "Not written: there is no adapted head yet (see the status of the marks).",
                true,
            );
        };
        let source = self
            .project
            .as_ref()
            .map_or("the faceadapt app".to_string(), |p| p.display().to_string());
        let units = self.history.doc.camera.units;
        match write_mesh(
            &self.model.model.mesh,
            a,
            units,
            Frame::Model,
            &source,
            path,
        ) {
            Ok(()) => self.say(format!("Exported the head {}.", path.display()), false),
            Err(e) => self.say(format!("Not written: {e}"), true),
        }
    }

    fn export_report(&mut self, path: &Path) {
        let Some(a) = self.adaptation() else {
            return self.say("Not written: there is no adapted head yet.", true);
        };
        let t = self.derived.adapt_ms / 1e3;
        let report = Report::new(
            &self.model.model,
            self.history.doc.camera.units,
            a,
            self.settings.stage.adapted(),
            Frame::Model,
            [0.0, 0.0, t],
        );
        let text = serde_json::to_string_pretty(&report).unwrap_or_default() + "\n";
        self.write(path, text.as_bytes(), "report");
    }

    /// Re-adapts when the document or the shown stage changed.
    pub fn refresh(&mut self) {
        let key = (self.history.version, self.settings.stage);
        if self.derived.version == Some(key) {
            return;
        }
        let before = self.derived.version;
        if before.map(|v| (v.0, v.1.adapted())) != Some((key.0, key.1.adapted())) {
            let t = Instant::now();
            let rig = match self.history.doc.given_rig() {
                Some(rig) => {
                    self.derived.estimate = None;
                    Ok(rig)
                }
                None => self.estimate_cameras(),
            };
            self.derived.rig = rig.as_ref().ok().copied();
            let options = AdaptOptions {
                stage: key.1.adapted(),
                ..Default::default()
            };
            let result = rig.and_then(|rig| {
                let views = self.history.doc.views(rig);
                adapt_with(&self.model.model, &views, &options).map_err(|e| e.to_string())
            });
            self.derived.suspect = match &result {
                Ok(a) => a
                    .residuals
                    .iter()
                    .filter(|r| r.robust_weight.is_some_and(|w| w < SUSPECT_WEIGHT))
                    .map(|r| self.model.model.features[r.feature].name.clone())
                    .collect(),
                Err(_) => Default::default(),
            };
            self.derived.result = Some(result);
            self.derived.adapt_ms = t.elapsed().as_secs_f64() * 1e3;
        }
        self.derived.version = Some(key);
        self.derive(key.0);
    }

    /// Both cameras estimated from the marks ([`CameraMode::Estimate`]),
    /// warm-started from the last estimate where only the marks changed.
    fn estimate_cameras(&mut self) -> Result<Rig, String> {
        let doc = &self.history.doc;
        let setup = &doc.estimate;
        let marks = VIEWS.map(|v| doc.placed(v));
        // Not an error yet: a new document has no marks.
        if marks.iter().all(|m| m.len() < 6) {
            self.derived.estimate = None;
            self.derived.estimate_key = None;
            return Err(
                "open two photos and place at least six points in each: the cameras are then estimated from them"
                    .into(),
            );
        }
        let t = Instant::now();
        let sizes = VIEWS.map(|v| doc.size(v));
        let key = (
            doc.estimate.clone(),
            sizes,
            doc.camera.units,
            doc.camera.side,
        );
        let input = EstimateInput {
            marks: [&marks[0], &marks[1]],
            cameras: std::array::from_fn(|k| CameraGuess {
                size_px: sizes[k],
                focal_px: setup.focal_px[k],
                locked: setup.locked[k],
            }),
            side: doc.camera.side,
            known_length: setup.length(),
            rig_per_model: self.model.units.metres() / doc.camera.units.metres(),
        };
        let options = EstimateOptions::default();
        let warm = match (&self.derived.estimate, &self.derived.estimate_key) {
            (Some(Ok(e)), Some(k)) if *k == key => {
                reestimate(&self.model.model, &input, &options, &e.state).ok()
            }
            _ => None,
        };
        let result = match warm {
            Some(e) => Ok(e),
            None => estimate_rig(&self.model.model, &input, &options),
        }
        .map_err(|e| format!("camera estimate: {e}"));
        let rig = result.as_ref().map(|e| e.rig).map_err(Clone::clone);
        self.derived.estimate = Some(result);
        self.derived.estimate_key = Some(key);
        self.derived.estimate_ms = t.elapsed().as_secs_f64() * 1e3;
        rig
    }

    /// The shown mesh of the adaptation (rig frame).
    pub fn shown_vertices(&self) -> Option<&[nalgebra::Point3<f64>]> {
        let a = self.adaptation()?;
        Some(match self.settings.stage {
            Shown::Rigid => &a.rigid_vertices,
            Shown::Prior | Shown::Full => &a.vertices,
        })
    }

    fn derive(&mut self, version: u64) {
        let doc = &self.history.doc;
        let rig = self.derived.rig.unwrap_or_else(|| doc.camera.rig());
        let mut residual_px: [BTreeMap<String, f64>; 2] = Default::default();
        let mut node_px: [BTreeMap<String, Point2<f64>>; 2] = Default::default();
        let mut frame = None;
        if let Some(vertices) = self.shown_vertices() {
            for view in VIEWS {
                let k = slot(view);
                let camera = rig.camera(view);
                for (name, mark) in &doc.marks[k] {
                    let (Mark::At(p), Some(f)) = (mark, self.model.model.feature_index(name))
                    else {
                        continue;
                    };
                    let v = vertices[self.model.model.features[f].vertex as usize];
                    if let Some(q) = camera.project(&v) {
                        residual_px[k].insert(name.clone(), (q - p).norm());
                        node_px[k].insert(name.clone(), q);
                    }
                }
            }
            frame = self
                .adaptation()
                .map(|a| frame_3d(a, vertices, &self.model.model.mesh.triangles, version));
        }
        self.derived.residual_px = residual_px;
        self.derived.node_px = node_px;
        self.derived.frame = frame;
    }

    fn autosave(&mut self) {
        let v = self.history.version;
        if !self.dirty() || v == self.autosaved.0 || self.autosaved.1.elapsed() < AUTOSAVE_EVERY {
            return;
        }
        let text = project_json(
            &self.history.doc,
            &self.settings,
            &self.recovery,
            self.project.as_deref(),
        );
        if let Some(dir) = self.recovery.parent() {
            let _ = std::fs::create_dir_all(dir);
        }
        if let Err(e) = write_atomic(&self.recovery, text.as_bytes()) {
            self.say(format!("Autosave failed: {e}"), true);
        }
        self.autosaved = (v, Instant::now());
    }

    /// Writes the recovery file now if there is unsaved work (the autosave,
    /// without its wait).
    pub fn autosave_now(&mut self) {
        self.autosaved.1 = Instant::now() - AUTOSAVE_EVERY;
        self.autosave();
    }
}

/// The 3D view's vertices: the shown mesh in the model frame with normals.
fn frame_3d(
    a: &Adaptation,
    vertices: &[nalgebra::Point3<f64>],
    triangles: &[[u32; 3]],
    version: u64,
) -> (Arc<viewport::Frame>, glam::Vec3, f32) {
    let positions: Vec<_> = vertices.iter().map(|v| a.to_model_frame(v)).collect();
    let normals = face_core::io::export::vertex_normals(&positions, triangles);
    let (mut lo, mut hi) = (glam::Vec3::splat(f32::MAX), glam::Vec3::splat(f32::MIN));
    let out = positions
        .iter()
        .zip(&normals)
        .map(|(p, n)| {
            let q = glam::Vec3::new(p.x as f32, p.y as f32, p.z as f32);
            lo = lo.min(q);
            hi = hi.max(q);
            viewport::Vertex {
                position: q.to_array(),
                normal: [n.x as f32, n.y as f32, n.z as f32],
            }
        })
        .collect();
    let frame = viewport::Frame {
        version,
        vertices: out,
    };
    (
        Arc::new(frame),
        (lo + hi) / 2.0,
        ((hi - lo).length() / 2.0).max(1e-6),
    )
}

/// The photo extensions the app opens.
const PHOTO_EXTENSIONS: &[&str] = &["jpg", "jpeg", "png"];

fn is_photo(path: &Path) -> bool {
    extension(path).is_some_and(|e| PHOTO_EXTENSIONS.contains(&e.as_str()))
}

/// A native file dialog for `pick`; the command to run with its answer.
fn pick_file(pick: Pick) -> Option<Command> {
    let d = rfd::FileDialog::new();
    let project = ["json"];
    Some(match pick {
        Pick::Open => Command::Open(
            d.add_filter("Project or views", &project)
                .add_filter("Photo", PHOTO_EXTENSIONS)
                .pick_file()?,
        ),
        Pick::Photo(view) => {
            Command::OpenPhoto(view, d.add_filter("Photo", PHOTO_EXTENSIONS).pick_file()?)
        }
        Pick::SaveAs => Command::SaveAs(
            d.add_filter("faceadapt project", &project)
                .set_file_name("head.faceproj.json")
                .save_file()?,
        ),
        Pick::ExportMesh => Command::ExportMesh(
            d.add_filter("glTF binary", &["glb"])
                .add_filter("Wavefront OBJ", &["obj"])
                .set_file_name("head.glb")
                .save_file()?,
        ),
        Pick::ExportReport => Command::ExportReport(
            d.add_filter("Report", &["json"])
                .set_file_name("report.json")
                .save_file()?,
        ),
        Pick::ExportViews => Command::ExportViews(
            d.add_filter("Views", &["json"])
                .set_file_name("views.json")
                .save_file()?,
        ),
    })
}

impl eframe::App for FaceApp {
    fn logic(&mut self, ctx: &egui::Context, _frame: &mut eframe::Frame) {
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
            self.ui.confirm_close = true;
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
        if self.ui.confirm_close {
            commands.extend(crate::panels::close_dialog(ui.ctx()));
        }
        let ctx = ui.ctx().clone();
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
        ui.horizontal(|ui| {
            for view in VIEWS {
                let k = slot(view);
                let size = self.history.doc.size(view);
                let texture = self.history.doc.photos[k]
                    .as_ref()
                    .and_then(|p| self.textures.get(p))
                    .map(|(t, _)| t.clone());
                ui.allocate_ui(egui::vec2(width, height), |ui| {
                    let state = &mut self.ui.photos[k];
                    // The mapping of this frame, for the wireframe.
                    let rect =
                        egui::Rect::from_min_size(ui.cursor().min, egui::vec2(width, height));
                    crate::photo_view::frame_marks(state, rect, size, &self.history.doc.marks[k]);
                    let (origin, scale) = crate::photo_view::mapping(state, rect, size);
                    let colour = match self.settings.stage {
                        Shown::Rigid => Color32::from_rgba_unmultiplied(120, 180, 255, 60),
                        Shown::Prior => Color32::from_rgba_unmultiplied(255, 220, 140, 60),
                        Shown::Full => Color32::from_rgba_unmultiplied(255, 255, 255, 55),
                    };
                    let wire = self
                        .shown_vertices()
                        .filter(|_| self.settings.wireframe)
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
                        size,
                        wireframe: wire,
                        residual_px: &self.derived.residual_px[k],
                        node_px: &self.derived.node_px[k],
                        selected,
                        suspect: &self.derived.suspect,
                        names: self.settings.names,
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
