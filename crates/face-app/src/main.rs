//! `face-app [PROJECT | VIEWS | FRONT_PHOTO [PROFILE_PHOTO]]`: the faceadapt desktop app.
use face_app::{FaceApp, Options};

fn main() -> eframe::Result {
    let open: Vec<std::path::PathBuf> = std::env::args_os()
        .skip(1)
        .map(std::path::PathBuf::from)
        .collect();
    if open.iter().any(|p| p == "--help" || p == "-h") {
        println!(
            "usage: face-app [PROJECT.json | VIEWS.json | FRONT.jpg [PROFILE.jpg]]\n\nOpens the faceadapt app, optionally on a project, a views file, or the frontal and the\nprofile photo (their cameras are then estimated from the points you place)."
        );
        return Ok(());
    }
    let native = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title("faceadapt")
            .with_app_id("faceadapt")
            .with_inner_size([1280.0, 800.0])
            .with_drag_and_drop(true),
        ..Default::default()
    };
    eframe::run_native(
        "faceadapt",
        native,
        Box::new(move |cc| {
            Ok(Box::new(FaceApp::new(
                cc,
                Options {
                    open,
                    recovery: None,
                    detect: true,
                },
            )))
        }),
    )
}
