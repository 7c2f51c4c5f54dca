//! The head's texture from the photos: made by one function for the export
//! ([`TextureInputs::make`], at the export's size, on the UI thread) and
//! for the 3D view's "Texture" toggle (at [`VIEW_SIDE`], on a thread of its
//! own, as `photo_load` reads photos). The view's texture is remade once the
//! adaptation settles (not during a drag: it takes about 0.3 s), one at a
//! time; the last one made from the same photos stays shown meanwhile.
use std::path::PathBuf;
use std::sync::{Arc, mpsc};
use std::time::Instant;

use face_core::adapt::Adaptation;
use face_core::camera::Rig;
use face_core::io::definition::LoadedModel;
use face_core::symmetry::Plane;
use face_core::texture::{Photo as TexturePhoto, Texture, mirror_plane, texture};
use image::RgbaImage;
use nalgebra::Point3;

use super::FaceApp;
use crate::document::{VIEWS, slot};
use crate::project::Shown;
use crate::viewport::Skin;

/// The side of the 3D view's texture: a quarter of the export's texels,
/// made in a quarter of its time, and still more than the view shows.
pub const VIEW_SIDE: u32 = 1024;

/// What a texture is made from, owned so that it can go to a thread.
pub(super) struct TextureInputs {
    model: Arc<LoadedModel>,
    /// The head's vertices, rig frame.
    vertices: Vec<Point3<f64>>,
    /// The face's symmetry plane on the head (rig frame), where known.
    mirror: Option<Plane>,
    rig: Rig,
    /// The photos the texture is taken from: each view's that has marks.
    photos: PhotoKey,
}

/// Which photos a texture is taken from, and the sizes their marks were
/// placed on.
#[derive(Clone, Debug, PartialEq)]
struct PhotoKey {
    paths: [Option<PathBuf>; 2],
    sizes: [Option<[u32; 2]>; 2],
}

impl PhotoKey {
    /// The document's: each view's photo that has marks, and its size.
    fn of(app: &FaceApp) -> PhotoKey {
        let doc = &app.history.doc;
        let paths = VIEWS.map(|v| {
            doc.photos[slot(v)]
                .clone()
                .filter(|_| !doc.placed(v).is_empty())
        });
        let sizes = std::array::from_fn(|k| doc.sizes[k].filter(|_| paths[k].is_some()));
        PhotoKey { paths, sizes }
    }
}

/// The photos as read for a texture (`face_detect::photo::read_for_texture`),
/// kept for the view's next texture from the same photos.
pub(super) struct ReadPhotos {
    key: PhotoKey,
    images: [Option<RgbaImage>; 2],
    /// Why a photo was left out.
    warnings: Vec<String>,
}

/// A texture made, or why none was.
pub(super) struct Made {
    /// The texture; None where no photo could be used or it failed.
    pub texture: Option<Texture>,
    /// Why a photo was left out, or no texture made.
    pub warnings: Vec<String>,
    /// The photos it was made from.
    photos: Arc<ReadPhotos>,
}

impl TextureInputs {
    /// The texture's inputs for the head `vertices` (rig frame) of the
    /// adaptation `a`: the cameras it ran on and the document's photos
    /// that have marks. None where there are no cameras yet or the model
    /// has no UVs.
    pub(super) fn new(
        app: &FaceApp,
        a: &Adaptation,
        vertices: &[Point3<f64>],
    ) -> Option<TextureInputs> {
        let (Some(rig), Some(_)) = (app.derived.rig, &app.model.model.mesh.uvs) else {
            return None;
        };
        Some(TextureInputs {
            model: app.model.clone(),
            vertices: vertices.to_vec(),
            mirror: mirror_plane(&app.model.model, a),
            rig,
            photos: PhotoKey::of(app),
        })
    }

    /// The texture `face-cli adapt` makes, `side` texels a side, from the
    /// photos `read` holds where they are these inputs' (else read now).
    pub(super) fn make(&self, side: u32, read: Option<Arc<ReadPhotos>>) -> Made {
        let photos = match read.filter(|r| r.key == self.photos) {
            Some(r) => r,
            None => {
                let paths = self.photos.paths.each_ref().map(|p| p.as_deref());
                let (images, warnings) =
                    face_detect::photo::read_for_texture(paths, self.photos.sizes);
                Arc::new(ReadPhotos {
                    key: self.photos.clone(),
                    images,
                    warnings,
                })
            }
        };
        let mut warnings = photos.warnings.clone();
        let given: Vec<TexturePhoto> = photos
            .images
            .iter()
            .zip(VIEWS)
            .filter_map(|(image, v)| {
                Some(TexturePhoto {
                    camera: *self.rig.camera(v),
                    image: image.as_ref()?,
                })
            })
            .collect();
        let texture = match given.is_empty() {
            true => None,
            false => {
                let mesh = &self.model.model.mesh;
                texture(
                    &mesh.triangles,
                    mesh.uvs.as_ref(),
                    &self.vertices,
                    self.mirror.as_ref(),
                    &given,
                    side,
                )
                .map_err(|e| warnings.push(format!("no texture: {e}")))
                .ok()
            }
        };
        drop(given);
        Made {
            texture,
            warnings,
            photos,
        }
    }
}

/// What the view's texture is made for: an adaptation (its number,
/// `Derived::adaptations`) and the stage whose mesh is shown.
#[derive(Clone, Copy, Debug, PartialEq)]
struct SkinKey {
    adaptation: u64,
    stage: Shown,
}

/// The 3D view's texture: the one shown, the one being made. Kept in
/// [`super::Derived`], so that a new document starts without either.
#[derive(Default)]
pub struct ViewSkin {
    /// The texture last made, shown while a newer one is made from the
    /// same photos.
    shown: Option<Arc<Skin>>,
    /// The photos it was made from.
    shown_from: Option<PhotoKey>,
    /// What the last texture was made (or tried) for.
    made_for: Option<SkinKey>,
    /// The texture being made.
    job: Option<Job>,
    /// The photos the last texture was made from (the export's texture
    /// takes them too, where they are still the document's).
    pub(super) photos: Option<Arc<ReadPhotos>>,
    /// Why the last texture left a photo out or was not made.
    warnings: Vec<String>,
    /// How long the last texture took to make (reading the photos
    /// included where they were read for it), milliseconds.
    made_ms: Option<f64>,
}

/// How the 3D view's last texture was made.
#[derive(Clone, Copy, Debug)]
pub struct TextureMade<'a> {
    /// How long it took (reading the photos included where they were read
    /// for it), milliseconds; None before the first.
    pub made_ms: Option<f64>,
    /// Why it left a photo out, or none was made.
    pub warnings: &'a [String],
}

/// A texture being made on its own thread.
struct Job {
    key: SkinKey,
    /// The photos it is made from.
    photos: PhotoKey,
    result: mpsc::Receiver<Done>,
}

/// What the thread hands back.
struct Done {
    skin: Option<Arc<Skin>>,
    warnings: Vec<String>,
    /// The photos it was made from (None: it failed before it read them).
    photos: Option<Arc<ReadPhotos>>,
    ms: Option<f64>,
}

impl FaceApp {
    /// Why the 3D view cannot be textured now, if it cannot.
    pub fn texture_unavailable(&self) -> Option<&'static str> {
        let doc = &self.history.doc;
        if self.model.model.mesh.uvs.is_none() {
            Some("The head has no texture coordinates (UVs): no texture can be laid on it.")
        } else if !VIEWS
            .iter()
            .any(|&v| doc.photos[slot(v)].is_some() && !doc.placed(v).is_empty())
        {
            Some(
                "The texture is taken from the photos with points: open a photo and place its points first.",
            )
        } else if self.adaptation().is_none() {
            Some("There is no adapted head to texture yet.")
        } else {
            None
        }
    }

    /// The texture the 3D view draws the head with: None while the toggle
    /// is off, the head cannot be textured, or no texture is made yet.
    pub fn view_skin(&self) -> Option<&Arc<Skin>> {
        let skin = &self.derived.skin;
        // Not another photo's skin on this head while its own is made.
        let current = skin.shown_from.as_ref() == Some(&PhotoKey::of(self));
        match self.ui.textured && self.texture_unavailable().is_none() && current {
            true => skin.shown.as_ref(),
            false => None,
        }
    }

    /// How the view's last texture was made.
    pub fn view_texture_made(&self) -> TextureMade<'_> {
        TextureMade {
            made_ms: self.derived.skin.made_ms,
            warnings: &self.derived.skin.warnings,
        }
    }

    /// Whether the view's texture is being made.
    pub fn texturing(&self) -> bool {
        self.derived.skin.job.is_some()
    }

    /// The view's texture: takes one made, and starts the next where the
    /// toggle is on and the head has settled on another adaptation than
    /// the last texture's (called each frame).
    pub(super) fn update_skin(&mut self) {
        let skin = &mut self.derived.skin;
        if let Some(job) = &skin.job {
            let done = match job.result.try_recv() {
                Ok(done) => done,
                // One at a time: the next starts when this one is done.
                Err(mpsc::TryRecvError::Empty) => return,
                Err(mpsc::TryRecvError::Disconnected) => Done {
                    skin: None,
                    warnings: vec!["no texture: the thread making it stopped".into()],
                    photos: None,
                    ms: None,
                },
            };
            skin.made_for = Some(job.key);
            if done.skin.is_some() {
                skin.shown = done.skin;
                skin.shown_from = Some(job.photos.clone());
            }
            skin.job = None;
            if done.photos.is_some() {
                skin.photos = done.photos;
            }
            skin.warnings = done.warnings;
            skin.made_ms = done.ms;
        }
        // Not while a point or a number is dragged, nor while the head
        // cannot be textured.
        let settled = !self.history.dragging() && !self.ctx.input(|i| i.pointer.any_down());
        if !self.ui.textured || !settled || self.texture_unavailable().is_some() {
            return;
        }
        let key = SkinKey {
            adaptation: self.derived.adaptations,
            stage: self.settings.stage,
        };
        if self.derived.skin.made_for == Some(key) {
            return;
        }
        let inputs = match (self.adaptation(), self.shown_vertices()) {
            (Some(a), Some(vertices)) => TextureInputs::new(self, a, vertices),
            _ => None,
        };
        let Some(inputs) = inputs else {
            self.derived.skin.made_for = Some(key);
            return;
        };
        let photos = inputs.photos.clone();
        let (send, result) = mpsc::channel();
        let (read, wake) = (self.derived.skin.photos.clone(), self.ctx.clone());
        let spawned = std::thread::Builder::new()
            .name("texture".into())
            .spawn(move || {
                let t = Instant::now();
                let made = inputs.make(VIEW_SIDE, read);
                let mesh = &inputs.model.model.mesh;
                let skin = made
                    .texture
                    .map(|t| Arc::new(Skin::new(&t.image, &mesh.triangles, &t.uvs)));
                // A superseded job has no receiver: its result is dropped.
                let _ = send.send(Done {
                    skin,
                    warnings: made.warnings,
                    photos: Some(made.photos),
                    ms: Some(t.elapsed().as_secs_f64() * 1e3),
                });
                wake.request_repaint();
            });
        match spawned {
            Ok(_) => {
                self.derived.skin.job = Some(Job {
                    key,
                    photos,
                    result,
                });
                // The next frame shows that it is being made.
                self.ctx.request_repaint();
            }
            Err(e) => {
                self.derived.skin.made_for = Some(key);
                self.derived.skin.warnings =
                    vec![format!("no texture: cannot start making it: {e}")];
            }
        }
    }
}
