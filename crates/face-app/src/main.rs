//! `face-app [PROJECT | VIEWS | PHOTO]`: the faceadapt desktop app.
use face_app::{FaceApp, Options};

fn main() -> eframe::Result {
    let mut args = std::env::args_os().skip(1);
    let open = args.next().map(std::path::PathBuf::from);
    if open.as_ref().is_some_and(|p| p == "--help" || p == "-h") {
        println!(
            "usage: face-app [PROJECT.json | VIEWS.json | PHOTO]\n\nOpens the faceadapt app, optionally on a project, views file or photo."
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
                },
            )))
        }),
    )
}
