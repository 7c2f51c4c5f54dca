//! What the app's test files share: paths, a harness, and pointer gestures.
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used)]
use std::path::{Path, PathBuf};
use std::sync::Arc;

use egui::{Pos2, vec2};
use egui_kittest::Harness;
use face_app::document::Mark;
use face_app::{FaceApp, Options};
use face_core::camera::View;

pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

pub fn example() -> PathBuf {
    root().join("assets/examples/person-1/views.json")
}

pub fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("faceadapt-app-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

pub fn app(open: Option<PathBuf>, dir: &Path) -> Harness<'static, FaceApp> {
    app_sized(open.into_iter().collect(), dir, vec2(1280.0, 800.0))
}

pub fn app_sized(open: Vec<PathBuf>, dir: &Path, size: egui::Vec2) -> Harness<'static, FaceApp> {
    app_with(open, dir, size, false)
}

/// The app opening `open`, its window `size`; `detect`: whether new
/// photos get their points found automatically.
pub fn app_with(
    open: Vec<PathBuf>,
    dir: &Path,
    size: egui::Vec2,
    detect: bool,
) -> Harness<'static, FaceApp> {
    let recovery = dir.to_path_buf();
    let mut h = Harness::builder()
        .with_size(size)
        .wgpu()
        .build_eframe(move |cc| {
            FaceApp::new(
                cc,
                Options {
                    open,
                    recovery: Some(recovery),
                    detect,
                },
            )
        });
    h.run_steps(3);
    settle(&mut h);
    h
}

/// Runs frames until no photo is loading (each is read on a thread of its
/// own), then two more, for what the photos change.
pub fn settle(h: &mut Harness<'_, FaceApp>) {
    let start = std::time::Instant::now();
    while h.state().photos_loading() {
        assert!(
            start.elapsed() < std::time::Duration::from_secs(60),
            "the photos are still loading after a minute"
        );
        std::thread::sleep(std::time::Duration::from_millis(5));
        h.step();
    }
    h.run_steps(2);
}

#[derive(Debug)]
pub struct Dropped(PathBuf);

impl egui::DroppedFile for Dropped {
    fn path(&self) -> &Path {
        &self.0
    }
    fn bytes(&self) -> Result<Vec<u8>, String> {
        std::fs::read(&self.0).map_err(|e| e.to_string())
    }
}

pub fn drop_file(h: &mut Harness<'_, FaceApp>, path: &Path, at: Pos2) {
    h.hover_at(at);
    h.input_mut()
        .dropped_files
        .push(Arc::new(Dropped(path.to_path_buf())));
    h.run_steps(2);
    settle(h);
}

pub fn mark(h: &Harness<'_, FaceApp>, view: View, name: &str) -> Option<Mark> {
    h.state().document().marks[face_app::document::slot(view)]
        .get(name)
        .copied()
}

pub fn drag(h: &mut Harness<'_, FaceApp>, from: Pos2, by: egui::Vec2) {
    h.hover_at(from);
    h.step();
    h.drag_at(from);
    h.step();
    for i in 1..=8 {
        h.hover_at(from + by * (i as f32 / 8.0));
        h.step();
    }
    h.drop_at(from + by);
    h.run_steps(2);
}

pub fn phone_example() -> PathBuf {
    root().join("assets/examples/phone-1/views.json")
}

/// The phone example's lenses (mm, 35 mm equivalent) as focal lengths in
/// pixels of its 3024 x 4032 photos.
pub fn phone_focal(lens_mm: f64) -> f64 {
    lens_mm / 43.267 * 5040.0
}
