//! What one frame of a drag costs on the shipped head, on the paper's rig and
//! on two phone photos whose cameras are re-estimated at each step: the
//! adaptation the drag triggers (with the estimate), and the whole CPU frame (adaptation, residuals, the 3D
//! view's vertices and normals, both wireframes, layout and tessellation).
//! GPU time is not included (the headless harness does not render).
//!
//! `cargo bench -p face-app --bench frame`
use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use egui_kittest::Harness;
use face_app::app::Command;
use face_app::document::Mark;
use face_app::{FaceApp, Options};
use face_core::camera::View;
use nalgebra::Vector2;

/// A drag of the nose tip in the example `dir` (`person-1`: the paper's
/// rig; `phone-1`: both cameras estimated, warm-started at each step).
fn drag_in(c: &mut Criterion, dir: &str, what: &str) {
    let example = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../assets/examples")
        .join(dir)
        .join("views.json");
    // A recovery folder of its own, so no earlier session's work is offered.
    let recovery =
        std::env::temp_dir().join(format!("faceadapt-bench-{dir}-{}", std::process::id()));
    let mut h = Harness::builder()
        .with_size(egui::vec2(1280.0, 800.0))
        .build_eframe(|cc| {
            FaceApp::new(
                cc,
                Options {
                    open: vec![example],
                    recovery: Some(recovery),
                    detect: false,
                },
            )
        });
    h.run_steps(2);
    // The photos are read on threads of their own: measure with them shown.
    while h.state().photos_loading() {
        std::thread::sleep(std::time::Duration::from_millis(5));
        h.step();
    }
    let ctx = h.ctx.clone();
    let Some(Mark::At(start)) = h.state().document().marks[0].get("nose_tip").copied() else {
        panic!("the example places the nose tip");
    };
    let mut k = 0u32;
    let mut next = move || {
        k += 1;
        Command::DragTo {
            view: View::Front,
            name: "nose_tip".into(),
            to: start + Vector2::new((k % 20) as f64 * 0.5, 0.0),
        }
    };
    c.bench_function(&format!("app, {what}: adapt after a drag step"), |b| {
        b.iter(|| {
            h.state_mut().run(&ctx, next());
            h.state_mut().refresh();
            black_box(h.state().adaptation().map(|a| a.vertices.len()));
        })
    });
    c.bench_function(
        &format!("app, {what}: whole CPU frame of a drag step"),
        |b| {
            b.iter(|| {
                h.state_mut().run(&ctx, next());
                h.step();
            })
        },
    );
}

fn drag(c: &mut Criterion) {
    drag_in(c, "person-1", "the paper's rig");
    drag_in(c, "phone-1", "cameras estimated");
}

criterion_group!(benches, drag);
criterion_main!(benches);
