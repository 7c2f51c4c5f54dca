//! Per-stage timings of one adaptation with the identity prior (needs `../shared/data`).
//! `cargo run --release -p face-core --example timing`
use face_core::adapt::{AdaptOptions, adapt_with};
use face_core::io::ict::{IctData, locate};
use face_core::synthetic::{
    DEFAULT_LAYOUT, Rng, SHIPPED_MODES, SceneParams, ict_model_with_modes, random_scene,
};

fn main() {
    let Some(dir) = locate() else {
        return eprintln!("skipped: ../shared/data/ict-facekit not found");
    };
    let data = IctData::load(&dir).expect("ICT data");
    let model = ict_model_with_modes(&data, DEFAULT_LAYOUT, SHIPPED_MODES).expect("model");
    let scene = random_scene(&data, &mut Rng::new(1), &SceneParams::default());
    let mut best = [f64::MAX; 5];
    let mut rounds = 0;
    let mut evaluations = 0;
    for _ in 0..200 {
        let a = adapt_with(&model, &scene.views, &AdaptOptions::default()).expect("adapts");
        let t = a.timings;
        if let Some(p) = &a.prior {
            (rounds, evaluations) = (p.rounds, p.evaluations);
        }
        for (b, v) in best
            .iter_mut()
            .zip([t.points_s, t.rigid_s, t.prior_s, t.parts_s, t.mesh_s])
        {
            *b = b.min(v);
        }
    }
    println!(
        "best of 200, microseconds: points {:.1}, rigid {:.1}, prior {:.1} ({rounds} rounds, {evaluations} evaluations), parts {:.1}, mesh {:.1}",
        best[0] * 1e6,
        best[1] * 1e6,
        best[2] * 1e6,
        best[3] * 1e6,
        best[4] * 1e6
    );
}
