//! The 3D view at its closest zoom, on the nose and the mouth, in the
//! rigid and the full stage (egui_kittest with wgpu, as `tests/app.rs`).
//! The head is an open surface: between the lips (and in the eyes) the view
//! sees its inside, which must be drawn dark as the xtask's photos draw it,
//! not lit as skin (it showed as bright bands between the lips).
#![allow(clippy::unwrap_used, clippy::expect_used)]
use std::path::{Path, PathBuf};

use egui::vec2;
use egui_kittest::Harness;
use face_app::app::Command;
use face_app::project::{Settings, Shown};
use face_app::viewport::Orbit;
use face_app::{FaceApp, Options};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The inside's colour in `viewport.wgsl` (the xtask's `INSIDE`).
const INSIDE: [u8; 3] = [60, 35, 35];

#[test]
fn the_3d_view_close_up_draws_the_inside_of_the_mouth_dark_in_both_stages() {
    let dir = std::env::temp_dir().join(format!("faceadapt-app-mouth-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let recovery = dir.join("recovery.faceproj.json");
    let open = root().join("assets/examples/person-1/views.json");
    let mut h = Harness::builder()
        .with_size(vec2(1280.0, 800.0))
        .with_pixels_per_point(2.0)
        .wgpu()
        .build_eframe(move |cc| {
            FaceApp::new(
                cc,
                Options {
                    open: vec![open],
                    recovery: Some(recovery),
                    detect: false,
                },
            )
        });
    h.run_steps(3);
    let ctx = h.ctx.clone();
    // The closest zoom the wheel allows, from the front: the view's centre
    // is the mouth.
    let orbit = Orbit {
        distance: 1.2,
        ..Orbit::default()
    };
    h.state_mut().run(&ctx, Command::Orbit(orbit));
    for (stage, name) in [(Shown::Full, "full"), (Shown::Rigid, "rigid")] {
        let settings = Settings {
            stage,
            ..h.state().settings
        };
        h.state_mut().run(&ctx, Command::Settings(settings));
        h.run_steps(3);
        let image = h.render().unwrap();
        let rect = face_app::panels::view_3d_rect(&h.ctx).unwrap();
        let ppp = h.ctx.pixels_per_point();
        // The nose and the mouth: the middle three quarters across, from
        // near the top to below the lower lip.
        let (x, y) = (
            ((rect.min.x + 0.12 * rect.width()) * ppp) as u32,
            ((rect.min.y + 0.08 * rect.height()) * ppp) as u32,
        );
        let (w, hh) = (
            (0.76 * rect.width() * ppp) as u32,
            (0.64 * rect.height() * ppp) as u32,
        );
        let view = image::imageops::crop_imm(&image, x, y, w, hh).to_image();
        // The lips part along the whole mouth: a dark line of inside, not a
        // band of lit skin (there were none of these pixels with the inside lit).
        let inside = view
            .pixels()
            .filter(|p| (0..3).all(|c| p[c].abs_diff(INSIDE[c]) <= 2))
            .count();
        assert!(
            inside > 300,
            "{name}: {inside} pixels of the mouth's inside in the close-up"
        );
        egui_kittest::image_snapshot(&view, format!("view_mouth_{name}"));
    }
}
