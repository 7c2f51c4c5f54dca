//! Benchmarks of every stage on the ICT head (needs `../shared/data`; prints
//! a note and measures nothing without it).
//!
//! `cargo bench -p face-core --bench pipeline`
use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use face_core::adapt::{AdaptOptions, Stage, adapt_with};
use face_core::calibrate::{
    CameraGuess, EstimateInput, EstimateOptions, NO_OWN_SD, estimate_rig, reestimate,
};
use face_core::camera::ProfileSide;
use face_core::io::ict::{IctData, locate};
use face_core::model::Model;
use face_core::parts::{PartOptions, fit_part};
use face_core::prior::{PriorData, PriorOptions, fit_prior};
use face_core::rigid::{RigidOptions, fit_rigid};
use face_core::synthetic::{
    DEFAULT_LAYOUT, PhoneParams, Rng, SHIPPED_MODES, SceneParams, ict_model, ict_model_with_modes,
    ict_part_specs, phone_scene, random_scene,
};
use face_core::triangulate::triangulate;

fn stages(c: &mut Criterion) {
    let Some(dir) = locate() else {
        eprintln!("skipped: ../shared/data/ict-facekit not found");
        return;
    };
    let data = IctData::load(&dir).expect("ICT data");
    let model = ict_model(&data, DEFAULT_LAYOUT).expect("model");
    let mut rng = Rng::new(1);
    let scene = random_scene(&data, &mut rng, &SceneParams::default());
    let views = &scene.views;

    let pairs: Vec<_> = model
        .features
        .iter()
        .filter_map(|f| Some((*views.front.get(&f.name)?, *views.profile.get(&f.name)?)))
        .collect();
    c.bench_function(&format!("triangulate {} points", pairs.len()), |b| {
        b.iter(|| {
            for (f, p) in &pairs {
                black_box(triangulate(&views.rig, *f, *p).expect("ok"));
            }
        })
    });

    // The rigid fit on the 3D points of the feature vertices of a real person.
    for count in [20usize, 33] {
        let nodes: Vec<_> = (0..count).map(|i| model.node(i)).collect();
        let targets: Vec<_> = (0..count)
            .map(|i| scene.truth_in_rig[model.features[i].vertex as usize])
            .collect();
        c.bench_function(&format!("rigid fit, {count} points"), |b| {
            b.iter(|| {
                black_box(fit_rigid(&nodes, &targets, &[], &RigidOptions::default()).expect("ok"))
            })
        });
    }

    let specs = ict_part_specs();
    let part_problems: Vec<(Vec<_>, Vec<_>)> = specs
        .iter()
        .map(|s| {
            let ids: Vec<usize> = s
                .features
                .iter()
                .filter_map(|n| model.feature_index(n))
                .collect();
            (
                ids.iter().map(|&i| model.node(i)).collect(),
                ids.iter()
                    .map(|&i| scene.truth_in_model[model.features[i].vertex as usize])
                    .collect(),
            )
        })
        .collect();
    c.bench_function(&format!("fit all {} parts", part_problems.len()), |b| {
        b.iter(|| {
            for (n, t) in &part_problems {
                black_box(fit_part(n, t, &PartOptions::default()));
            }
        })
    });

    let rigid_only = AdaptOptions {
        stage: Stage::Rigid,
        ..Default::default()
    };
    let n = model.mesh.positions.len();
    c.bench_function(&format!("adapt, rigid stage, {n} vertices"), |b| {
        b.iter(|| black_box(adapt_with(&model, views, &rigid_only).expect("ok")))
    });
    c.bench_function(&format!("adapt, full without prior, {n} vertices"), |b| {
        b.iter(|| black_box(adapt_with(&model, views, &AdaptOptions::default()).expect("ok")))
    });
    // The shipped head's prior: the same model with its identity modes.
    let with_prior = ict_model_with_modes(&data, DEFAULT_LAYOUT, SHIPPED_MODES).expect("model");
    let modes = with_prior.modes().expect("modes");
    let ids: Vec<usize> = (0..with_prior.features.len()).collect();
    let nodes: Vec<_> = ids.iter().map(|&i| with_prior.node(i)).collect();
    let blocks: Vec<f64> = ids
        .iter()
        .flat_map(|&i| {
            let v = with_prior.features[i].vertex as usize;
            (0..3).flat_map(move |a| (0..modes.count()).map(move |k| modes.offset(k, v)[a]))
        })
        .collect();
    let targets: Vec<_> = ids
        .iter()
        .map(|&i| scene.truth_in_rig[with_prior.features[i].vertex as usize])
        .collect();
    let start = fit_rigid(&nodes, &targets, &[], &RigidOptions::default()).expect("rigid");
    let data_prior = PriorData {
        nodes: &nodes,
        blocks: &blocks,
        modes: modes.count(),
        targets: &targets,
        own_sd: &[],
        trusted: &[],
    };
    let sd = PriorOptions::default().point_sd * with_prior.size() * start.pose.scale;
    c.bench_function(
        &format!("prior fit, {} points, {} modes", nodes.len(), modes.count()),
        |b| {
            b.iter(|| {
                black_box(
                    fit_prior(&data_prior, &start.pose, sd, &PriorOptions::default()).expect("ok"),
                )
            })
        },
    );
    let prior_only = AdaptOptions {
        stage: Stage::Prior,
        ..Default::default()
    };
    c.bench_function(&format!("adapt, prior stage, {n} vertices"), |b| {
        b.iter(|| black_box(adapt_with(&with_prior, views, &prior_only).expect("ok")))
    });
    c.bench_function(
        &format!("adapt, full with prior (default), {n} vertices"),
        |b| {
            b.iter(|| {
                black_box(adapt_with(&with_prior, views, &AdaptOptions::default()).expect("ok"))
            })
        },
    );
    // Both cameras of two phone photos estimated from the marks.
    let phone = phone_scene(&data, &mut Rng::new(7), &PhoneParams::default());
    let guess = |focal_px| CameraGuess {
        size_px: phone.size_px,
        focal_px,
        locked: false,
    };
    let input = EstimateInput {
        mark_sd_px: [NO_OWN_SD; 2],
        marks: [&phone.views.front, &phone.views.profile],
        landmarks: [&[], &[]],
        cameras: [guess(None), guess(None)],
        side: ProfileSide::Right,
        known_length: None,
        rig_per_model: 1.0,
    };
    let estimate_options = EstimateOptions::default();
    let first = estimate_rig(&with_prior, &input, &estimate_options).expect("estimates");
    c.bench_function(
        &format!(
            "estimate both cameras from scratch, {} + {} marks, {} modes",
            phone.views.front.len(),
            phone.views.profile.len(),
            modes.count()
        ),
        |b| b.iter(|| black_box(estimate_rig(&with_prior, &input, &estimate_options).expect("ok"))),
    );
    // A drag: the nose tip moved 3 px, the estimate warm-started.
    let mut dragged = phone.views.front.clone();
    if let Some(p) = dragged.get_mut("nose_tip") {
        p.x += 3.0;
    }
    let moved = EstimateInput {
        marks: [&dragged, &phone.views.profile],
        ..input.clone()
    };
    c.bench_function("re-estimate both cameras after a drag (warm start)", |b| {
        b.iter(|| {
            black_box(reestimate(&with_prior, &moved, &estimate_options, &first.state).expect("ok"))
        })
    });
    // With the frontal landmarks a detector gives (every 20th face vertex,
    // as many as MediaPipe's 468): the drag's two steps.
    let landmarks: Vec<face_core::adapt::VertexMark> = (0..9409)
        .step_by(20)
        .filter_map(|v| {
            let px = phone.views.rig.front.project(&phone.truth_in_rig[v])?;
            Some(face_core::adapt::VertexMark {
                vertex: v as u32,
                px,
                sd_px: 2.0,
            })
        })
        .collect();
    let with_landmarks = EstimateInput {
        landmarks: [&landmarks, &[]],
        ..moved.clone()
    };
    let first_with = estimate_rig(&with_prior, &with_landmarks, &estimate_options).expect("ok");
    c.bench_function(
        &format!(
            "re-estimate both cameras after a drag (warm start), {} landmarks",
            landmarks.len()
        ),
        |b| {
            b.iter(|| {
                black_box(
                    reestimate(
                        &with_prior,
                        &with_landmarks,
                        &estimate_options,
                        &first_with.state,
                    )
                    .expect("ok"),
                )
            })
        },
    );
    let landmark_views = face_core::adapt::Views {
        rig: first_with.rig,
        landmarks: [landmarks.clone(), Vec::new()],
        point_sd: Default::default(),
        ..phone.views.clone()
    };
    c.bench_function(
        &format!(
            "adapt, full with prior, phone photos, {} landmarks",
            landmarks.len()
        ),
        |b| {
            b.iter(|| {
                black_box(
                    adapt_with(&with_prior, &landmark_views, &AdaptOptions::default()).expect("ok"),
                )
            })
        },
    );
    // One photo: its camera and the head from the front marks alone, then
    // the adaptation at the fitted head's depth.
    let empty = std::collections::BTreeMap::new();
    let one = EstimateInput {
        marks: [&phone.views.front, &empty],
        ..input.clone()
    };
    c.bench_function(
        &format!(
            "one photo: estimate ({} marks) and adapt at the prior's depth",
            phone.views.front.len()
        ),
        |b| {
            b.iter(|| {
                let e = estimate_rig(&with_prior, &one, &estimate_options).expect("ok");
                let views = face_core::adapt::Views {
                    rig: e.rig,
                    front: phone.views.front.clone(),
                    profile: empty.clone(),
                    landmarks: Default::default(),
                    point_sd: Default::default(),
                };
                let options = AdaptOptions {
                    one_photo_head: e.one_photo_head(),
                    ..Default::default()
                };
                black_box(adapt_with(&with_prior, &views, &options).expect("ok"))
            })
        },
    );
    let spline = AdaptOptions {
        spline: true,
        ..Default::default()
    };
    c.bench_function(
        &format!("adapt, full + residual spline, {n} vertices"),
        |b| b.iter(|| black_box(adapt_with(&model, views, &spline).expect("ok"))),
    );

    // A dense head: every triangle split into 10 x 10.
    let dense_mesh = face_core::subdivide::subdivide(&data.neutral, 10);
    let features = data.model_features();
    let t = std::time::Instant::now();
    let parts = face_core::layout::layout_parts(&dense_mesh, &features, &specs, DEFAULT_LAYOUT);
    let dense = Model::new(dense_mesh, features, parts).expect("dense model");
    eprintln!(
        "dense model of {} vertices prepared in {:.1} s (once per model)",
        dense.mesh.positions.len(),
        t.elapsed().as_secs_f64()
    );
    let n = dense.mesh.positions.len();
    let mut group = c.benchmark_group("dense");
    group.sample_size(20);
    group.bench_function(format!("adapt, full, {n} vertices"), |b| {
        b.iter(|| black_box(adapt_with(&dense, views, &AdaptOptions::default()).expect("ok")))
    });
    group.bench_function(format!("adapt, rigid stage, {n} vertices"), |b| {
        b.iter(|| black_box(adapt_with(&dense, views, &rigid_only).expect("ok")))
    });
    // The same dense head bound to the 11k model: adapt the model, then carry
    // the dense vertices (rigid and final meshes) by their binding.
    let binding = face_core::binding::Binding::new(&model.mesh, &dense.mesh.positions);
    let (mut rigid_dense, mut final_dense) = (Vec::new(), Vec::new());
    let coarse = model.mesh.positions.len();
    let options = AdaptOptions::default();
    group.bench_function(
        format!("bound to the {coarse}-vertex model: full, final mesh of {n} vertices"),
        |b| {
            b.iter(|| {
                let a = adapt_with(&model, views, &options).expect("ok");
                binding.apply(
                    &model.mesh,
                    &a.vertices,
                    a.rigid.pose.scale,
                    &mut final_dense,
                );
                black_box(&final_dense);
            })
        },
    );
    group.bench_function(
        format!("bound to the {coarse}-vertex model: full, rigid and final meshes of {n} vertices"),
        |b| {
            b.iter(|| {
                let a = adapt_with(&model, views, &options).expect("ok");
                let s = a.rigid.pose.scale;
                binding.apply(&model.mesh, &a.rigid_vertices, s, &mut rigid_dense);
                binding.apply(&model.mesh, &a.vertices, s, &mut final_dense);
                black_box((&rigid_dense, &final_dense));
            })
        },
    );
    group.finish();
}

criterion_group!(benches, stages);
criterion_main!(benches);
