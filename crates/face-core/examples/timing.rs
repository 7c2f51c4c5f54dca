//! Per-stage timings of one adaptation (needs `../shared/data`).
//! `cargo run --release -p face-core --example timing`
use face_core::adapt::{AdaptOptions, adapt_with};
use face_core::io::ict::{IctData, locate};
use face_core::synthetic::{DEFAULT_LAYOUT, Rng, SceneParams, ict_model, random_scene};

fn main() {
    let Some(dir) = locate() else {
        return eprintln!("skipped: ../shared/data/ict-facekit not found");
    };
    let data = IctData::load(&dir).expect("ICT data");
    let model = ict_model(&data, DEFAULT_LAYOUT).expect("model");
    let scene = random_scene(&data, &mut Rng::new(1), &SceneParams::default());
    let mut best = [f64::MAX; 4];
    for _ in 0..200 {
        let t = adapt_with(&model, &scene.views, &AdaptOptions::default())
            .expect("adapts")
            .timings;
        for (b, v) in best
            .iter_mut()
            .zip([t.points_s, t.rigid_s, t.parts_s, t.mesh_s])
        {
            *b = b.min(v);
        }
    }
    println!(
        "best of 200, microseconds: points {:.1}, rigid {:.1}, parts {:.1}, mesh {:.1}",
        best[0] * 1e6,
        best[1] * 1e6,
        best[2] * 1e6,
        best[3] * 1e6
    );
}
