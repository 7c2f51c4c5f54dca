//! Photos read and decoded off the UI thread: each load runs on a thread
//! of its own and the UI polls it each frame, so a slow disk or a large
//! photo never stops the window painting. A newer load for a view
//! supersedes an older one still running (whose result is dropped).
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::Duration;

use egui::{ColorImage, TextureHandle};
use face_core::adapt::VertexMark;
use face_core::camera::{ProfileSide, View};
use face_core::io::definition::LoadedModel;
use face_core::io::exif::{FocalFromExif, focal_from_exif};
use image::RgbaImage;
use nalgebra::Point2;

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
    /// What the photo is read for.
    pub purpose: Purpose,
    /// The typed-path prompt it was asked for by, shown again with the
    /// error if it fails.
    pub prompt: Option<PathPrompt>,
    result: mpsc::Receiver<Result<Decoded, String>>,
}

/// What a photo is read for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Purpose {
    /// The texture of the document's own photo (after opening a project).
    Texture,
    /// Opened for its view: its arrival is an edit, with the points found
    /// in it where the app finds them on new photos.
    Open,
    /// The points found in the view's photo, asked for again.
    FindPoints,
}

/// A photo as its thread hands it over.
struct Decoded {
    /// Upright, scaled down to the GPU's texture limit.
    image: ColorImage,
    /// The upright photo's size in pixels (marks are in these).
    size: [u32; 2],
    focal: Option<FocalFromExif>,
    /// The points found in it (when asked for), or why none were.
    found: Option<Result<Found, String>>,
}

/// The points found in a photo.
#[derive(Clone, Debug)]
pub struct Found {
    /// Feature -> where in the upright photo, how sure.
    pub points: BTreeMap<String, face_detect::Found>,
    /// The side a profile shows.
    pub side: Option<ProfileSide>,
    /// The photo's landmarks, tied to the head's vertices (the frontal
    /// photo's MediaPipe landmarks, the profile's ear).
    pub landmarks: Vec<VertexMark>,
}

impl Found {
    /// Feature -> pixel.
    pub fn marks(&self) -> Vec<(String, Point2<f64>)> {
        self.points.iter().map(|(n, f)| (n.clone(), f.at)).collect()
    }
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

/// The points of `view` found in the upright `photo` taken with a lens of
/// `focal_px`, for the features of `head`.
fn find(photo: &RgbaImage, view: View, focal_px: f64, head: &LoadedModel) -> Result<Found, String> {
    let rgb = image::DynamicImage::from(photo.clone()).to_rgb8();
    let model = &head.model;
    let (points, side, landmarks) = match view {
        View::Front => {
            let found = face_detect::front(rgb).map_err(|e| e.to_string())?;
            (found.points, None, found.landmarks)
        }
        View::Profile => {
            let found = face_detect::profile(
                rgb,
                model,
                &model.mesh.positions,
                focal_px,
                None,
                head.is_shipped_head(),
            )
            .map_err(|e| e.to_string())?;
            (found.points, Some(found.side), found.landmarks)
        }
    };
    let points = points
        .into_iter()
        .filter(|(n, _)| model.features.iter().any(|f| &f.name == n))
        .collect();
    Ok(Found {
        points,
        side,
        landmarks,
    })
}

/// Reads, decodes and scales `path` to at most `max_side` pixels a side,
/// finding `view`'s points in it where `detect` asks.
fn decode(
    path: &Path,
    max_side: u32,
    view: View,
    detect: Option<&LoadedModel>,
) -> Result<Decoded, String> {
    let mut img = read_photo(path)?;
    let size = [img.width(), img.height()];
    let focal = focal_from_exif(path, size);
    let focal_px = focal.as_ref().map_or_else(
        || f64::from(size[0]).hypot(f64::from(size[1])),
        |f| f.focal_px,
    );
    let found = detect.map(|d| find(&img, view, focal_px, d));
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
        focal,
        found,
    })
}

impl FaceApp {
    /// Starts reading `path` for `view` for `purpose`, replacing any load
    /// of that view still running.
    pub(super) fn start_load(
        &mut self,
        ctx: &egui::Context,
        view: View,
        path: &Path,
        purpose: Purpose,
    ) {
        let (send, result) = mpsc::channel();
        let max_side = ctx.input(|i| i.max_texture_side).max(64) as u32;
        let (thread_path, wake) = (path.to_path_buf(), ctx.clone());
        let detect = match purpose {
            Purpose::Texture => false,
            Purpose::Open => self.detect,
            Purpose::FindPoints => true,
        };
        let detect = detect.then(|| self.model.clone());
        let spawned = std::thread::Builder::new()
            .name("photo".into())
            .spawn(move || {
                // A superseded load has no receiver: its result is dropped.
                let _ = send.send(decode(&thread_path, max_side, view, detect.as_deref()));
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
            purpose,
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
                    match load.purpose {
                        Purpose::Texture => {}
                        Purpose::Open => self.install_photo(view, &load.path, &photo, d.found),
                        // Not where an undo or redo has put another photo
                        // in the view meanwhile.
                        Purpose::FindPoints
                            if self.history.doc.photos[slot(view)].as_ref() == Some(&load.path) =>
                        {
                            self.found_again(view, d.found)
                        }
                        Purpose::FindPoints => {}
                    }
                }
                Err(e) if load.purpose == Purpose::FindPoints => {
                    self.say(format!("No {view} points found: {e}"), true);
                }
                Err(e) if load.purpose == Purpose::Open => {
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

    /// What the view shows while its photo is read: "Loading front.jpg…".
    pub fn loading_text(&self, view: View) -> Option<String> {
        let load = self.loads[slot(view)].as_ref()?;
        let name = load.path.file_name()?.to_string_lossy();
        Some(match load.purpose {
            Purpose::FindPoints => format!("Finding the points in {name}…"),
            Purpose::Open if self.detect => format!("Loading {name} and finding its points…"),
            _ => format!("Loading {name}…"),
        })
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
