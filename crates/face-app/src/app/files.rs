//! Files: opening, saving, exporting, installing photos and the recovery file.
use std::path::{Path, PathBuf};
use std::time::Instant;

use face_core::adapt::Adaptation;
use face_core::camera::View;
use face_core::io::output::{Attached, Frame, MESH_EXTENSIONS, extension, write_mesh};
use face_core::io::report::Report;
use face_core::io::write::write_atomic;
use face_core::texture::{Encoded, ImageFormat};

use super::photo_load::{Found, Photo, Purpose};
use super::skin::TextureInputs;
use super::{AUTOSAVE_EVERY, Autosaved, Command, Derived, FaceApp, Offer, PathPrompt, Pick};
use crate::document::{Document, VIEWS, default_camera, slot};
use crate::edit::{Edit, History};
use crate::photo_view::PhotoState;
use crate::project::{project_json, read_project};

/// The side of an exported head's texture, as `face-cli adapt`'s default.
const TEXTURE_SIZE: u32 = 2048;

impl FaceApp {
    pub(super) fn open(&mut self, ctx: &egui::Context, path: &Path) {
        if is_photo(path) {
            // A photo still loading counts as there: two photos opened
            // at once go to the front and the profile.
            let there = |k: usize| self.history.doc.photos[k].is_some() || self.loads[k].is_some();
            let view = if !there(0) || there(1) {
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
                self.opened = Some(path.to_path_buf());
                self.fresh_views();
                self.say(format!("Opened {}.", path.display()), false);
                self.remember_dir(path);
                self.load_photos(ctx);
            }
            Err(e) => self.say(format!("Not opened: {e}"), true),
        }
    }

    /// Starts loading the document's photos' textures (after opening or
    /// restoring).
    pub(super) fn load_photos(&mut self, ctx: &egui::Context) {
        for view in VIEWS {
            if let Some(p) = self.history.doc.photos[slot(view)].clone()
                && !self.textures.contains_key(&p)
            {
                self.start_load(ctx, view, &p, Purpose::Texture);
            }
        }
    }

    /// Another person's views: nothing selected, the photos framed afresh
    /// and the 3D view at its start.
    pub(super) fn fresh_views(&mut self) {
        self.ui.selected = None;
        self.ui.photos = Default::default();
        self.ui.orbit = Default::default();
    }

    /// A new history at `doc` (opening a file is not an undoable edit);
    /// `dirty`: it is not what the project file holds. Photos still
    /// loading for the old document are dropped.
    pub(super) fn reset(&mut self, doc: Document, dirty: bool) {
        self.saved = (!dirty).then(|| doc.clone());
        self.history = History::new(doc);
        self.derived = Derived::default();
        self.loads = Default::default();
        self.ui.found = Default::default();
        self.ui.found_by_photo = Default::default();
        self.ui.replace = None;
        self.ui.exported = None;
        // Work not in a project file is written at the next autosave.
        self.autosaved = Autosaved::new(if dirty { u64::MAX } else { 0 });
    }

    /// Opens the photo `path` for `view`: at once where its texture is
    /// there and no points are to be found in it, else once read (and its
    /// points found) off the UI thread.
    pub(super) fn open_photo(&mut self, ctx: &egui::Context, view: View, path: &Path) {
        match self.textures.get(path).cloned().filter(|_| !self.detect) {
            Some(photo) => {
                self.loads[slot(view)] = None;
                self.install_photo(view, path, &photo, None);
            }
            None => self.start_load(ctx, view, path, Purpose::Open),
        }
    }

    /// Makes the loaded `photo` `view`'s: one undo step with the cameras
    /// fitted to it, where its EXIF data gives one its focal length, and
    /// the points `found` in it (the user's own are never replaced
    /// unasked).
    pub(super) fn install_photo(
        &mut self,
        view: View,
        path: &Path,
        photo: &Photo,
        found: Option<Result<Found, String>>,
    ) {
        let size = photo.size;
        let k = slot(view);
        let same_photo = self.history.doc.photos[k].as_deref() == Some(path);
        let group = self.action();
        let doc = &self.history.doc;
        let mut sizes = doc.sizes;
        sizes[k] = Some(size);
        if doc.camera == default_camera(doc.sizes) {
            self.history
                .apply(Edit::Camera(default_camera(sizes)), Some(group.clone()));
        }
        self.history.apply(
            Edit::Photo {
                view,
                path: path.to_path_buf(),
                size,
            },
            Some(group.clone()),
        );
        // An estimate starts from the photo's EXIF focal length, or from
        // none: another photo's lens says nothing of this one's.
        // (The same photo opened again keeps what the user set for it.)
        let focal = photo.focal.as_ref().map(|f| f.focal_px);
        let setup = &self.history.doc.estimate;
        if !same_photo && (setup.focal_px[k] != focal || setup.locked[k]) {
            let mut setup = setup.clone();
            setup.focal_px[k] = focal;
            setup.locked[k] = false;
            self.history
                .apply(Edit::Estimate(setup), Some(group.clone()));
        }
        // The points found in the new photo replace those the last
        // detection placed; the user's own only if they say so.
        let failed = matches!(found, Some(Err(_)));
        let told = match found {
            Some(Ok(found)) if found.points.is_empty() => None,
            Some(Ok(found)) if self.history.doc.marks[k].is_empty() => {
                Some(self.place_found(view, found, group, false))
            }
            Some(Ok(found)) => {
                let offer = Offer {
                    view,
                    found,
                    new_photo: true,
                };
                if self.own_marks(view) == 0 {
                    Some(self.take_offer(offer, group, false))
                } else {
                    self.ui.replace = Some(offer);
                    None
                }
            }
            Some(Err(e)) => Some(format!(
                "No {view} points found automatically ({e}): click the anchors instead."
            )),
            None => None,
        };
        self.history.end_group();
        self.ui.photos[k] = PhotoState::default();
        // A point chosen on the old photo is not placed by a click on the
        // new one.
        if self.ui.selected.as_ref().is_some_and(|(v, _)| *v == view) {
            self.ui.selected = None;
        }
        self.remember_dir(path);
        self.say(
            format!("Opened the {view} photo {}.", path.display()),
            false,
        );
        if let Some(told) = told {
            self.say(told, failed);
        }
    }

    pub(super) fn write(&mut self, path: &Path, bytes: &[u8], what: &str) -> bool {
        match write_atomic(path, bytes) {
            Ok(()) => {
                self.say(format!("Wrote the {what} {}.", path.display()), false);
                self.remember_dir(path);
                true
            }
            Err(e) => {
                self.say(format!("Not written: {e}"), true);
                false
            }
        }
    }

    pub(super) fn save(&mut self, path: &Path) {
        let text = project_json(&self.history.doc, &self.settings, path, None);
        if self.write(path, text.as_bytes(), "project") {
            self.project = Some(path.to_path_buf());
            self.saved = Some(self.history.doc.clone());
            let _ = std::fs::remove_file(&self.recovery.own);
        }
    }

    pub(super) fn export_mesh(&mut self, path: &Path) {
        if !extension(path).is_some_and(|e| MESH_EXTENSIONS.contains(&e.as_str())) {
            return self.say(
                format!(
                    "Not written: {}: the file must end in .glb or .obj",
                    path.display()
                ),
                true,
            );
        }
        // As face-cli writes them: the model's expressions into a GLB
        // (those the 3D view poses the head with).
        let glb = extension(path).as_deref() == Some("glb");
        if glb {
            self.carry_expressions();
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
        let (texture, warnings) = self.texture_for_export(a);
        let expressions = self.derived.carried().filter(|_| glb);
        let dropped = (!glb)
            .then(|| self.model.model.expressions().map(|e| e.names().len()))
            .flatten();
        match write_mesh(
            &self.model.model.mesh,
            a,
            units,
            Frame::Model,
            &source,
            path,
            Attached {
                texture: texture.as_ref(),
                expressions,
            },
        ) {
            Ok(()) => {
                let with = match (&texture, &expressions) {
                    (Some(_), Some(e)) => format!(
                        " with its texture from the photos and {} expressions",
                        e.names.len()
                    ),
                    (Some(_), None) => " with its texture from the photos".into(),
                    (None, Some(e)) => format!(" with {} expressions", e.names.len()),
                    (None, None) => String::new(),
                };
                let mut note = warnings
                    .iter()
                    .map(|w| format!(" ({w})"))
                    .collect::<String>();
                if let Some(n) = dropped {
                    note += &format!(" An OBJ holds no expressions: export a .glb for its {n}.");
                }
                self.say(
                    format!("Exported the head {}{with}.{note}", path.display()),
                    !warnings.is_empty(),
                );
                self.remember_dir(path);
                self.ui.exported = Some((path.to_path_buf(), self.base_name()));
            }
            Err(e) => self.say(format!("Not written: {e}"), true),
        }
    }

    /// The texture of `a` from the document's photos that have marks, as
    /// `face-cli adapt` makes it (and the 3D view, smaller), and why a
    /// photo was left out.
    fn texture_for_export(&self, a: &Adaptation) -> (Option<Encoded>, Vec<String>) {
        let Some(inputs) = TextureInputs::new(self, a, &a.vertices) else {
            return (None, Vec::new());
        };
        // The photos as the 3D view's texture last read them, where they
        // are still the document's (else read now).
        let made = inputs.make(TEXTURE_SIZE, self.derived.skin.photos.clone());
        let encoded = made.texture.map(|t| t.encoded(ImageFormat::Png));
        (encoded, made.warnings)
    }

    pub(super) fn export_report(&mut self, path: &Path) {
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

    pub(super) fn autosave(&mut self) {
        let v = self.history.version;
        // Back at what the project file holds: nothing to recover.
        if !self.dirty() {
            if self.autosaved.version != v && self.recovery.own.exists() {
                let _ = std::fs::remove_file(&self.recovery.own);
            }
            self.autosaved.version = v;
            return;
        }
        if v == self.autosaved.version || self.autosaved.at.elapsed() < AUTOSAVE_EVERY {
            return;
        }
        let text = project_json(
            &self.history.doc,
            &self.settings,
            &self.recovery.own,
            self.project.as_deref(),
        );
        if let Some(dir) = self.recovery.own.parent() {
            let _ = std::fs::create_dir_all(dir);
        }
        if let Err(e) = write_atomic(&self.recovery.own, text.as_bytes()) {
            self.say(format!("Autosave failed: {e}"), true);
        }
        self.autosaved = Autosaved::new(v);
    }

    /// Writes the recovery file now if there is unsaved work (the autosave,
    /// without its wait).
    pub fn autosave_now(&mut self) {
        self.autosaved.at = Instant::now() - AUTOSAVE_EVERY;
        self.autosave();
    }
}

/// The photo extensions the app opens.
const PHOTO_EXTENSIONS: &[&str] = &["jpg", "jpeg", "png"];

pub(super) fn is_photo(path: &Path) -> bool {
    extension(path).is_some_and(|e| PHOTO_EXTENSIONS.contains(&e.as_str()))
}

/// The command that does `pick` with the file the user chose.
pub fn command_for(pick: Pick, path: PathBuf) -> Command {
    match pick {
        Pick::Open => Command::Open(path),
        Pick::Photo(view) => Command::OpenPhoto(view, path),
        Pick::SaveAs => Command::SaveAs(path),
        Pick::ExportMesh => Command::ExportMesh(path),
        Pick::ExportReport => Command::ExportReport(path),
        Pick::ExportViews => Command::ExportViews(path),
    }
}

/// A native file dialog for `pick`, starting at `start` (a folder, or a
/// file to save to); None when cancelled or when no dialog could open.
fn native_dialog(pick: Pick, start: &Path) -> Option<PathBuf> {
    let mut d = rfd::FileDialog::new();
    let (dir, name) = match start.extension() {
        Some(_) => (start.parent(), start.file_name()),
        None => (Some(start), None),
    };
    if let Some(dir) = dir.filter(|d| d.is_dir()) {
        d = d.set_directory(dir);
    }
    if let Some(name) = name {
        d = d.set_file_name(name.to_string_lossy());
    }
    let project = ["json"];
    match pick {
        Pick::Open => d
            .add_filter("Project or views", &project)
            .add_filter("Photo", PHOTO_EXTENSIONS)
            .pick_file(),
        Pick::Photo(_) => d.add_filter("Photo", PHOTO_EXTENSIONS).pick_file(),
        Pick::SaveAs => d.add_filter("faceadapt project", &project).save_file(),
        Pick::ExportMesh => d
            .add_filter("glTF binary", &["glb"])
            .add_filter("Wavefront OBJ", &["obj"])
            .save_file(),
        Pick::ExportReport | Pick::ExportViews => d.add_filter("JSON", &project).save_file(),
    }
}

/// A dialog that answers faster than this did not open: no one cancels
/// that fast.
const DIALOG_FAILED_WITHIN: std::time::Duration = std::time::Duration::from_millis(400);

impl FaceApp {
    /// Asks for a file: the native dialog, or, where none can open, a
    /// typed path (with the last folder or the default file filled in).
    pub(super) fn pick(&mut self, ctx: &egui::Context, pick: Pick) {
        if !self.ui.no_dialog {
            let t = Instant::now();
            if let Some(path) = native_dialog(pick, &self.default_path(pick)) {
                return self.run(ctx, command_for(pick, path));
            }
            if t.elapsed() >= DIALOG_FAILED_WITHIN {
                return; // cancelled
            }
            self.ui.no_dialog = true;
        }
        let note = self.ui.no_dialog.then(|| {
            "No file dialog can open here (no desktop portal or zenity): type the path.".into()
        });
        self.prompt(pick, note);
    }

    /// Opens the typed-path prompt for `pick` at its default path.
    pub(super) fn prompt(&mut self, pick: Pick, note: Option<String>) {
        self.next_group += 1;
        let mut text = self.default_path(pick).display().to_string();
        // A folder to open from ends in a separator: a name typed after it
        // is a file in it.
        if matches!(pick, Pick::Open | Pick::Photo(_)) && !text.ends_with(std::path::MAIN_SEPARATOR)
        {
            text.push(std::path::MAIN_SEPARATOR);
        }
        self.ui.prompt = Some(PathPrompt {
            serial: self.next_group,
            pick,
            text,
            note,
        });
    }

    /// Where this person's head was last exported: none after another
    /// front photo or project (whose default name is another's).
    pub fn exported(&self) -> Option<&Path> {
        let (path, of) = self.ui.exported.as_ref()?;
        (*of == self.base_name()).then_some(path.as_path())
    }

    /// Where a file of `pick` goes by default: next to the project (or the
    /// front photo), named after it, a head where this person's was last
    /// exported (the same project, or front photo without one); for
    /// opening, the last folder used.
    pub fn default_path(&self, pick: Pick) -> PathBuf {
        let base = self.base_name();
        let with = |ext: &str| {
            let mut s = base.clone().into_os_string();
            s.push(ext);
            PathBuf::from(s)
        };
        match pick {
            Pick::Open | Pick::Photo(_) => self.last_dir(),
            Pick::SaveAs => with(".faceproj.json"),
            Pick::ExportMesh => self
                .exported()
                .map_or_else(|| with(".glb"), Path::to_path_buf),
            Pick::ExportReport => with(".report.json"),
            Pick::ExportViews => with(".views.json"),
        }
    }

    /// The project's path without `.faceproj.json`, else `<front photo>-head`
    /// beside the front photo, else `head` in the last folder.
    fn base_name(&self) -> PathBuf {
        if let Some(p) = &self.project {
            let s = p.to_string_lossy();
            let stem = s
                .strip_suffix(".faceproj.json")
                .or_else(|| s.strip_suffix(".json"))
                .unwrap_or(&s);
            return PathBuf::from(stem);
        }
        if let Some(photo) = &self.history.doc.photos[0]
            && let Some(stem) = photo.file_stem()
        {
            let photo = whole(photo);
            return photo.with_file_name(format!("{}-head", stem.to_string_lossy()));
        }
        self.last_dir().join("head")
    }

    /// Remembers `path`'s folder, made whole ([`whole`]): a file named on
    /// the command line by its bare name has the empty path for its parent,
    /// which a prompt would show as "/".
    fn remember_dir(&mut self, path: &Path) {
        self.ui.last_dir = whole(path).parent().map(Path::to_path_buf);
    }

    /// The folder of the last file opened or written, else the current one.
    fn last_dir(&self) -> PathBuf {
        self.ui
            .last_dir
            .clone()
            .or_else(|| std::env::current_dir().ok())
            .unwrap_or_default()
    }
}

/// `path` as a prompt should show it: absolute, without `..` (resolved
/// where the file exists, else made absolute as it is).
fn whole(path: &Path) -> PathBuf {
    std::fs::canonicalize(path)
        .or_else(|_| std::path::absolute(path))
        .unwrap_or_else(|_| path.to_path_buf())
}
