//! Prints the accuracy table on synthetic people (needs `../shared/data`).
//!
//! `cargo run --release -p face-core --example accuracy -- [PEOPLE] [SEED]`
//!
//! For each person: the mean distance (mm) from the adapted face area
//! (ICT vertices 0..=9408) to the true surface, after the rigid stage and
//! after the full adaptation with each layout and option set; and how far
//! the one-view feature points were placed from the truth by each rule.
use face_core::adapt::{AdaptOptions, Fill, OneViewRule, Placement, Stage, adapt_with};
use face_core::io::ict::{IctData, locate};
use face_core::layout::Layout;
use face_core::parts::{PartOptions, RotationRule};
use face_core::surface::SurfaceIndex;
use face_core::synthetic::{
    DEFAULT_LAYOUT, Rng, SceneParams, ict_model, mean_surface_distance, random_scene,
};

const FACE: std::ops::Range<usize> = 0..9409;
const DEFAULT: usize = 6;

fn main() {
    let mut args = std::env::args().skip(1);
    let people: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(50);
    let seed: u64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(1);
    let Some(dir) = locate() else {
        eprintln!("skipped: ../shared/data/ict-facekit not found (set FACEADAPT_ICT_DIR)");
        return;
    };
    let data = IctData::load(&dir).expect("ICT data");
    let local = ict_model(&data, DEFAULT_LAYOUT).expect("model");
    let paper = ict_model(&data, Layout::Paper).expect("model");
    let no_parts =
        face_core::Model::new(data.neutral.clone(), data.model_features(), vec![]).expect("model");
    let line_gradient = PartOptions {
        rotation: RotationRule::LineGradient,
        ..Default::default()
    };
    let harmonic = AdaptOptions {
        fill: Fill::Harmonic,
        ..Default::default()
    };
    let variants: Vec<(&str, &face_core::Model, AdaptOptions)> = vec![
        (
            "rigid stage",
            &local,
            AdaptOptions {
                stage: Stage::Rigid,
                ..Default::default()
            },
        ),
        (
            "paper: paper layout, eq. 5-7, harmonic border",
            &paper,
            AdaptOptions {
                parts: line_gradient,
                ..harmonic.clone()
            },
        ),
        (
            "paper layout, Kabsch, harmonic border",
            &paper,
            harmonic.clone(),
        ),
        (
            "local layout, eq. 5-7, harmonic fill",
            &local,
            AdaptOptions {
                parts: line_gradient,
                ..harmonic.clone()
            },
        ),
        (
            "local layout, Kabsch, harmonic fill",
            &local,
            harmonic.clone(),
        ),
        (
            "local layout, no stretch, spline-guided fill",
            &local,
            AdaptOptions {
                parts: PartOptions {
                    stretch: false,
                    ..Default::default()
                },
                ..Default::default()
            },
        ),
        (
            "local layout, spline-guided fill (default)",
            &local,
            AdaptOptions::default(),
        ),
        (
            "default + residual spline",
            &local,
            AdaptOptions {
                spline: true,
                ..Default::default()
            },
        ),
        (
            "default, one-view points at model depth",
            &local,
            AdaptOptions {
                one_view: OneViewRule::ModelDepth,
                ..Default::default()
            },
        ),
        (
            "default, mirrored across the model's plane",
            &local,
            AdaptOptions {
                one_view: OneViewRule::ModelPlane,
                ..Default::default()
            },
        ),
        (
            "reference: spline warp alone, no parts",
            &no_parts,
            AdaptOptions::default(),
        ),
    ];

    let mut sums = vec![Vec::new(); variants.len()];
    let mut placement: std::collections::BTreeMap<&str, Vec<f64>> = Default::default();
    let mut rng = Rng::new(seed);
    let params = SceneParams::default();
    let mut time = Vec::new();
    for _ in 0..people {
        let scene = random_scene(&data, &mut rng, &params);
        let index = SurfaceIndex::new(&scene.truth_in_rig, &data.neutral.triangles);
        for (k, (_, model, options)) in variants.iter().enumerate() {
            let t = std::time::Instant::now();
            let a = adapt_with(model, &scene.views, options).expect("adapt");
            if k == DEFAULT {
                time.push(t.elapsed().as_secs_f64());
                for p in &a.points {
                    let truth = scene.truth_in_rig[model.features[p.feature].vertex as usize];
                    let rule = match p.placement {
                        Placement::BothViews { .. } => "both views",
                        Placement::Mirrored { .. } => "one view: mirrored",
                        Placement::Midplane => "one view: midplane",
                        Placement::ModelDepth => "one view: model depth",
                    };
                    placement
                        .entry(rule)
                        .or_default()
                        .push((p.point_in_rig - truth).norm() * 10.0);
                }
            }
            let verts = if k == 0 {
                &a.rigid_vertices
            } else {
                &a.vertices
            };
            sums[k].push(mean_surface_distance(&index, verts, FACE.clone()) * 10.0);
        }
    }
    let stats = |v: &[f64]| {
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / v.len() as f64).sqrt();
        let mut s = v.to_vec();
        s.sort_by(f64::total_cmp);
        (mean, sd, s[s.len() / 2], s[s.len() - 1])
    };
    println!(
        "{people} synthetic people (seed {seed}): spread 1.5, turn <= 8 deg, f 1500-3500 px, b 60-150 cm, noise 0-2 px"
    );
    println!("mean distance of the face area (ICT vertices 0..=9408) to the true surface, mm\n");
    println!("| variant | mean | sd | median | worst |\n|---|---|---|---|---|");
    for ((name, _, _), v) in variants.iter().zip(&sums) {
        let (m, sd, med, max) = stats(v);
        println!("| {name} | {m:.3} | {sd:.3} | {med:.3} | {max:.3} |");
    }
    println!("\nfeature points placed, distance to the truth, mm (default options)\n");
    println!("| rule | points | mean | worst |\n|---|---|---|---|");
    for (rule, v) in &placement {
        let (m, _, _, max) = stats(v);
        println!("| {rule} | {} | {m:.3} | {max:.3} |", v.len());
    }
    let (m, _, med, _) = stats(&time);
    println!(
        "\nadapt() with default options: mean {:.3} ms, median {:.3} ms per person (this includes first-touch effects; see the benchmarks)",
        m * 1e3,
        med * 1e3
    );
}
