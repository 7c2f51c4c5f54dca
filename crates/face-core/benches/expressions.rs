//! Benchmarks of the expressions: carrying the 53 onto an adapted head each
//! way, applying weights (the app's live preview), and writing them as GLB
//! morph targets (needs `../shared/data`; measures nothing without it).
//!
//! `cargo bench -p face-core --bench expressions`
use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use face_core::adapt::adapt;
use face_core::expressions::{Transfer, transfer};
use face_core::io::export::{Morphs, glb_bytes_textured};
use face_core::io::ict::{IctData, locate};
use face_core::synthetic::{
    DEFAULT_LAYOUT, Rng, SHIPPED_MODES, SceneParams, ict_model_with_modes, random_scene,
};
use nalgebra::Point3;

fn expressions(c: &mut Criterion) {
    let Some(dir) = locate() else {
        eprintln!("skipped: ../shared/data/ict-facekit not found");
        return;
    };
    let data = IctData::load(&dir).expect("ICT data");
    let model = ict_model_with_modes(&data, DEFAULT_LAYOUT, SHIPPED_MODES)
        .expect("model")
        .with_expressions(data.expressions().expect("expressions"))
        .expect("model");
    let scene = random_scene(&data, &mut Rng::new(1), &SceneParams::default());
    let a = adapt(&model, &scene.views).expect("adapts");
    let adapted: Vec<Point3<f64>> = a.vertices.iter().map(|v| a.to_model_frame(v)).collect();
    let expressions = model.expressions().expect("expressions");
    let n = expressions.len();
    for (name, how) in [
        ("copy", Transfer::Copy),
        ("local map", Transfer::Local),
        ("gradients", Transfer::Gradient),
    ] {
        c.bench_function(&format!("carry {n} expressions: {name}"), |b| {
            b.iter(|| black_box(transfer(&model.mesh, expressions, &adapted, 1.0, how)))
        });
    }
    let carried = transfer(&model.mesh, expressions, &adapted, 1.0, Transfer::Copy);
    let weights: Vec<f32> = (0..n).map(|k| if k % 5 == 0 { 0.5 } else { 0.0 }).collect();
    c.bench_function(
        &format!("apply {} of {n} expressions", n.div_ceil(5)),
        |b| b.iter(|| black_box(carried.apply(&adapted, &weights))),
    );
    for sparse in [true, false] {
        let morphs = Morphs {
            expressions: &carried,
            sparse,
        };
        let kind = if sparse { "sparse" } else { "dense" };
        let bytes = glb_bytes_textured(&model.mesh, &adapted, "bench", None, Some(morphs));
        eprintln!("GLB with {n} {kind} targets: {} bytes", bytes.len());
        c.bench_function(&format!("GLB with {n} {kind} morph targets"), |b| {
            b.iter(|| {
                black_box(glb_bytes_textured(
                    &model.mesh,
                    &adapted,
                    "bench",
                    None,
                    Some(morphs),
                ))
            })
        });
    }
    let plain = glb_bytes_textured(&model.mesh, &adapted, "bench", None, None);
    eprintln!("GLB without targets: {} bytes", plain.len());
}

criterion_group!(benches, expressions);
criterion_main!(benches);
