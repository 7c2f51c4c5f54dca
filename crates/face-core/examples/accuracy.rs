//! Prints the accuracy tables on synthetic people (needs `../shared/data`).
//!
//! `cargo run --release -p face-core --example accuracy -- [PEOPLE] [SEED] [KIND] [NOISE]`
//!
//! - KIND `in` (default): people drawn from the identity modes (1.5x their
//!   spread); `off`: the same plus smooth shape outside the modes' span
//!   (eight bumps of 2.5 mm spread, [`off_span_bumps`]).
//! - NOISE `lo-hi`: the range of the pixel noise's standard deviation
//!   (default `0-2`).
//! - `sweep [PEOPLE] [ONLY]` as the first argument instead: the prior's
//!   settings one at a time (modes kept, point SD, loss, one-view
//!   re-placement) on both kinds; ONLY keeps the rows whose name starts so.
//!
//! For each person: the mean distance (mm) from the adapted face area
//! (ICT vertices 0..=9408) to the true surface after each variant, and how
//! far the feature points were placed from the truth by each rule.
use face_core::adapt::{AdaptOptions, Fill, OneViewRule, Placement, Stage, adapt_with};
use face_core::io::ict::{IctData, locate};
use face_core::layout::Layout;
use face_core::model::Model;
use face_core::parts::{PartOptions, RotationRule};
use face_core::prior::{PriorOptions, RobustLoss};
use face_core::surface::SurfaceIndex;
use face_core::synthetic::{
    DEFAULT_LAYOUT, Rng, SHIPPED_MODES, SceneParams, ict_model, mean_surface_distance, random_scene,
};

const FACE: std::ops::Range<usize> = 0..9409;

type Variant<'a> = (String, &'a Model, AdaptOptions);

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(dir) = locate() else {
        eprintln!("skipped: ../shared/data/ict-facekit not found (set FACEADAPT_ICT_DIR)");
        return;
    };
    let data = IctData::load(&dir).expect("ICT data");
    let all_modes = data.modes().expect("modes");
    let local = ict_model(&data, DEFAULT_LAYOUT).expect("model");
    let with_modes = |k: usize| {
        local
            .clone()
            .with_modes(all_modes.truncated(k))
            .expect("modes")
    };
    if args.first().map(String::as_str) == Some("sweep") {
        let people = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(30);
        let only = args.get(2).cloned().unwrap_or_default();
        return sweep(&data, &with_modes, people, &only);
    }
    let people: usize = args.first().and_then(|a| a.parse().ok()).unwrap_or(50);
    let seed: u64 = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(1);
    let off = args.get(2).map(String::as_str) == Some("off");
    let noise = args
        .get(3)
        .and_then(|a| a.split_once('-'))
        .and_then(|(a, b)| Some((a.parse().ok()?, b.parse().ok()?)))
        .unwrap_or((0.0, 2.0));
    let paper = ict_model(&data, Layout::Paper).expect("model");
    let no_parts = Model::new(data.neutral.clone(), data.model_features(), vec![]).expect("model");
    let shipped = with_modes(SHIPPED_MODES);
    let line_gradient = PartOptions {
        rotation: RotationRule::LineGradient,
        ..Default::default()
    };
    let harmonic = AdaptOptions {
        fill: Fill::Harmonic,
        ..Default::default()
    };
    let stage = |stage| AdaptOptions {
        stage,
        ..Default::default()
    };
    let v = |name: &str, model, options| (name.to_string(), model, options);
    let variants: Vec<Variant> = vec![
        v("rigid stage", &local, stage(Stage::Rigid)),
        v(
            "paper: paper layout, eq. 5-7, harmonic border",
            &paper,
            AdaptOptions {
                parts: line_gradient,
                ..harmonic.clone()
            },
        ),
        v("local layout, Kabsch, harmonic fill", &local, harmonic),
        v(
            "without prior: local layout, spline-guided fill (the old default)",
            &local,
            AdaptOptions::default(),
        ),
        v(
            "reference: spline warp alone, no parts",
            &no_parts,
            AdaptOptions::default(),
        ),
        v("prior stage alone", &shipped, stage(Stage::Prior)),
        v(
            "prior, then parts and border (default)",
            &shipped,
            AdaptOptions::default(),
        ),
        v(
            "prior, then parts, border and residual spline",
            &shipped,
            AdaptOptions {
                spline: true,
                ..Default::default()
            },
        ),
        v(
            "prior, one-view points at model depth",
            &shipped,
            AdaptOptions {
                one_view: OneViewRule::ModelDepth,
                ..Default::default()
            },
        ),
    ];
    let default = 6;
    let params = SceneParams {
        noise_px: noise,
        off_span_cm: if off { 0.25 } else { 0.0 },
        ..Default::default()
    };
    let (sums, placement, time, quantisation) =
        measure(&data, &variants, default, &params, people, seed);
    println!(
        "{people} synthetic people (seed {seed}){}: spread 1.5, turn <= 8 deg, f 1500-3500 px, b 60-150 cm, noise {}-{} px",
        if off {
            ", with shape outside the modes' span (8 bumps, 2.5 mm)"
        } else {
            ""
        },
        noise.0,
        noise.1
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
    let means: Vec<f64> = quantisation.iter().map(|q| q.0).collect();
    let qmax = quantisation.iter().map(|q| q.1).fold(0.0, f64::max);
    let (qm, ..) = stats(&means);
    println!(
        "16-bit modes against the f32 originals, the true people's face area: mean {:.6} mm, worst vertex {:.6} mm",
        qm, qmax
    );
}

type Measured = (
    Vec<Vec<f64>>,
    std::collections::BTreeMap<&'static str, Vec<f64>>,
    Vec<f64>,
    Vec<(f64, f64)>,
);

fn measure(
    data: &IctData,
    variants: &[Variant],
    default: usize,
    params: &SceneParams,
    people: usize,
    seed: u64,
) -> Measured {
    let mut sums = vec![Vec::new(); variants.len()];
    let mut placement: std::collections::BTreeMap<&str, Vec<f64>> = Default::default();
    let mut time = Vec::new();
    let mut quantisation = Vec::new();
    let modes = data.modes().expect("modes");
    let mut rng = Rng::new(seed);
    for _ in 0..people {
        let mut weights_rng = rng.clone();
        let scene = random_scene(data, &mut rng, params);
        if variants.len() > 1 {
            // The same person from the quantised modes (in-span part only).
            let w: Vec<f64> = (0..data.mode_count)
                .map(|_| params.spread * weights_rng.normal())
                .collect();
            let exact = data.person(&w);
            let quantised = modes.apply(&data.neutral.positions, &w);
            let e: Vec<f64> = FACE
                .map(|v| (exact[v] - quantised[v]).norm() * 10.0)
                .collect();
            quantisation.push((
                e.iter().sum::<f64>() / e.len() as f64,
                e.iter().copied().fold(0.0, f64::max),
            ));
        }
        let index = SurfaceIndex::new(&scene.truth_in_rig, &data.neutral.triangles);
        for (k, (_, model, options)) in variants.iter().enumerate() {
            let t = std::time::Instant::now();
            let a = adapt_with(model, &scene.views, options).expect("adapt");
            if k == default {
                time.push(t.elapsed().as_secs_f64());
                for p in &a.points {
                    let truth = scene.truth_in_rig[model.features[p.feature].vertex as usize];
                    let rule = match p.placement {
                        Placement::BothViews { .. } => "both views",
                        Placement::Mirrored { .. } => "one view: mirrored",
                        Placement::Midplane => "one view: midplane",
                        Placement::ModelDepth => "one view: model depth",
                        Placement::PriorDepth => "one view: prior depth",
                    };
                    placement
                        .entry(rule)
                        .or_default()
                        .push((p.point_in_rig - truth).norm() * 10.0);
                }
            }
            let verts = if options.stage == Stage::Rigid {
                &a.rigid_vertices
            } else {
                &a.vertices
            };
            sums[k].push(mean_surface_distance(&index, verts, FACE.clone()) * 10.0);
        }
    }
    (sums, placement, time, quantisation)
}

fn stats(v: &[f64]) -> (f64, f64, f64, f64) {
    if v.is_empty() {
        return (0.0, 0.0, 0.0, 0.0);
    }
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / v.len() as f64).sqrt();
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    (mean, sd, s[s.len() / 2], s[s.len() - 1])
}

/// The prior's settings, one at a time around the default, on both kinds
/// of people (seed 2: not the seed of the tables).
fn sweep(data: &IctData, with_modes: &dyn Fn(usize) -> Model, people: usize, only: &str) {
    let shipped = with_modes(SHIPPED_MODES);
    let prior = |p: PriorOptions| AdaptOptions {
        prior: p,
        ..Default::default()
    };
    let base = PriorOptions::default();
    let mut rows: Vec<(String, Model, AdaptOptions)> = Vec::new();
    for k in [10, 20, 30, 40, 50, 75, 100] {
        rows.push((format!("modes {k}"), with_modes(k), AdaptOptions::default()));
    }
    for sd in [0.003, 0.006, 0.009, 0.012, 0.018, 0.024] {
        let o = prior(PriorOptions {
            point_sd: sd,
            ..base
        });
        rows.push((format!("point sd {sd}"), shipped.clone(), o));
    }
    for (name, loss) in [
        ("squared", RobustLoss::Squared),
        ("huber 2", RobustLoss::Huber { k: 2.0 }),
        ("cauchy 2", RobustLoss::Cauchy { k: 2.0 }),
        ("cauchy 3", RobustLoss::Cauchy { k: 3.0 }),
        ("cauchy 5", RobustLoss::Cauchy { k: 5.0 }),
    ] {
        rows.push((
            format!("loss {name}"),
            shipped.clone(),
            prior(PriorOptions { loss, ..base }),
        ));
    }
    rows.push((
        "one-view points placed again".into(),
        shipped.clone(),
        prior(PriorOptions {
            replace_one_view: true,
            ..base
        }),
    ));
    println!(
        "| setting | in span: prior | in span: full | off span: prior | off span: full |\n|---|---|---|---|---|"
    );
    for (name, model, options) in rows.iter().filter(|r| r.0.starts_with(only)) {
        let mut cells = Vec::new();
        for off in [0.0, 0.25] {
            let params = SceneParams {
                off_span_cm: off,
                ..Default::default()
            };
            let variants: Vec<Variant> = vec![
                (
                    "prior".into(),
                    model,
                    AdaptOptions {
                        stage: Stage::Prior,
                        ..options.clone()
                    },
                ),
                ("full".into(), model, options.clone()),
            ];
            let (sums, ..) = measure(data, &variants, 1, &params, people, 2);
            cells.extend(sums.iter().map(|v| format!("{:.3}", stats(v).0)));
        }
        println!("| {name} | {} |", cells.join(" | "));
    }
}
