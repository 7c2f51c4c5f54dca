//! Photos read and decoded off the UI thread: each load runs on a thread
//! of its own and the UI polls it each frame, so a slow disk or a large
//! photo never stops the window painting. A newer load for a view
//! supersedes an older one still running (whose result is dropped).
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::Duration;

use egui::{ColorImage, TextureHandle};
use face_core::camera::View;
use face_core::io::exif::{FocalFromExif, focal_from_exif};

use super::{FaceApp, PathPrompt};
use crate::document::{VIEWS, slot};
use crate::photo::read_photo;

/// How often a frame polls the loads still running (each also wakes the UI
/// when it ends; this covers one that ended without a word).
const POLL_EVERY: Duration = Duration::from_millis(100);

/// A photo being read on its own thread.
pub(super) struct PhotoLoad {
    /// The photo.
    pub path: PathBuf,
    /// Opened for its view (its arrival is an edit), else the texture of
    /// the document's own photo (after opening a project).
    pub open: bool,
    /// The typed-path prompt it was asked for by, shown again with the
    /// error if it fails.
    pub prompt: Option<PathPrompt>,
    result: mpsc::Receiver<Result<Decoded, String>>,
}

/// A photo as its thread hands it over.
struct Decoded {
    /// Upright, scaled down to the GPU's texture limit.
    image: ColorImage,
    /// The upright photo's size in pixels (marks are in these).
    size: [u32; 2],
    focal: Option<FocalFromExif>,
}

/// A loaded photo: its texture, size and EXIF focal length.
#[derive(Clone)]
pub(super) struct Photo {
    /// The texture (scaled down where the GPU's limit is below the size).
    pub texture: TextureHandle,
    /// The photo's size in pixels.
    pub size: [u32; 2],
    /// The focal length its EXIF data gives, if any.
    pub focal: Option<FocalFromExif>,
}

/// Reads, decodes and scales `path` to at most `max_side` pixels a side.
fn decode(path: &Path, max_side: u32) -> Result<Decoded, String> {
    let mut img = read_photo(path)?;
    let size = [img.width(), img.height()];
    if size[0] > max_side || size[1] > max_side {
        let s = max_side as f64 / size[0].max(size[1]) as f64;
        let (w, h) = ((size[0] as f64 * s) as u32, (size[1] as f64 * s) as u32);
        img = image::imageops::resize(
            &img,
            w.max(1),
            h.max(1),
            image::imageops::FilterType::Triangle,
        );
    }
    let pixels = [img.width() as usize, img.height() as usize];
    Ok(Decoded {
        image: ColorImage::from_rgba_unmultiplied(pixels, img.as_raw()),
        size,
        focal: focal_from_exif(path, size),
    })
}

impl FaceApp {
    /// Starts reading `path` for `view` (see [`PhotoLoad::open`]), replacing
    /// any load of that view still running.
    pub(super) fn start_load(&mut self, ctx: &egui::Context, view: View, path: &Path, open: bool) {
        let (send, result) = mpsc::channel();
        let max_side = ctx.input(|i| i.max_texture_side).max(64) as u32;
        let (thread_path, wake) = (path.to_path_buf(), ctx.clone());
        let spawned = std::thread::Builder::new()
            .name("photo".into())
            .spawn(move || {
                // A superseded load has no receiver: its result is dropped.
                let _ = send.send(decode(&thread_path, max_side));
                wake.request_repaint();
            });
        if let Err(e) = spawned {
            return self.say(
                format!("{}: cannot start reading: {e}", path.display()),
                true,
            );
        }
        self.loads[slot(view)] = Some(PhotoLoad {
            path: path.to_path_buf(),
            open,
            prompt: None,
            result,
        });
    }

    /// Installs the photos whose loads ended (called each frame).
    pub(super) fn poll_loads(&mut self, ctx: &egui::Context) {
        for view in VIEWS {
            let k = slot(view);
            let Some(load) = self.loads[k].take() else {
                continue;
            };
            let decoded = match load.result.try_recv() {
                Ok(d) => d,
                Err(mpsc::TryRecvError::Empty) => {
                    self.loads[k] = Some(load);
                    ctx.request_repaint_after(POLL_EVERY);
                    continue;
                }
                Err(mpsc::TryRecvError::Disconnected) => Err(format!(
                    "{}: the photo could not be decoded (its reader stopped)",
                    load.path.display()
                )),
            };
            match decoded {
                Ok(d) => {
                    let texture = ctx.load_texture(
                        load.path.display().to_string(),
                        d.image,
                        egui::TextureOptions::LINEAR,
                    );
                    let photo = Photo {
                        texture,
                        size: d.size,
                        focal: d.focal,
                    };
                    self.textures.insert(load.path.clone(), photo.clone());
                    if load.open {
                        self.install_photo(view, &load.path, &photo);
                    }
                }
                Err(e) if load.open => {
                    let e = format!("Not opened: {e}");
                    if let Some(mut prompt) = load.prompt
                        && self.ui.prompt.is_none()
                    {
                        prompt.note = Some(e.clone());
                        self.ui.prompt = Some(prompt);
                    }
                    self.say(e, true);
                }
                Err(e) => self.say(e, true),
            }
        }
    }

    /// The photo being read for `view`, if one is.
    pub fn loading(&self, view: View) -> Option<&Path> {
        self.loads[slot(view)].as_ref().map(|l| l.path.as_path())
    }

    /// Whether any photo is being read.
    pub fn photos_loading(&self) -> bool {
        self.loads.iter().any(Option::is_some)
    }
}
