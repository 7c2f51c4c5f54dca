//! Phone photos of synthetic people: both cameras estimated from the marks
//! (needs `../shared/data`).
//!
//! `cargo run --release -p face-core --example cameras -- [PEOPLE] [SEED] [in|off] [MODES] [GUESS_SD] [POINT_SD] [FREE_SD]`
//!
//! MODES, GUESS_SD, POINT_SD, FREE_SD: the estimate's options (defaults: [`EstimateOptions`]).
//!
//! For each person, two phone photos (26, 52 or 77 mm lenses, the head
//! filling 35-70 % of the frame, the side photo 60-120 degrees from the
//! front, tilt, roll, aim, 1-4 px marking noise); the head adapted on the
//! true cameras, on cameras estimated with EXIF-like focal guesses and
//! without, with and without a known length (outer eye corners). Shape:
//! mean surface distance (mm) after the best similarity onto the truth;
//! size: that similarity's scale.
use face_core::adapt::{AdaptOptions, Views, adapt_with};
use face_core::calibrate::{
    CameraGuess, EstimateInput, EstimateOptions, KnownLength, NO_OWN_SD, estimate_rig,
};
use face_core::io::ict::{IctData, locate};
use face_core::surface::SurfaceIndex;
use face_core::synthetic::{
    DEFAULT_LAYOUT, PhoneParams, Rng, SHIPPED_MODES, ict_model_with_modes, phone_scene,
    similarity_error,
};

const FACE: std::ops::Range<usize> = 0..9409;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(dir) = locate() else {
        eprintln!("skipped: ../shared/data/ict-facekit not found (set FACEADAPT_ICT_DIR)");
        return;
    };
    let people: usize = args.first().and_then(|a| a.parse().ok()).unwrap_or(24);
    let seed: u64 = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(1);
    let off = args.get(2).map(String::as_str) == Some("off");
    let data = IctData::load(&dir).expect("ICT data");
    let model = ict_model_with_modes(&data, DEFAULT_LAYOUT, SHIPPED_MODES).expect("model");
    let params = PhoneParams {
        off_span_cm: if off { 0.25 } else { 0.0 },
        ..Default::default()
    };
    let mut options = EstimateOptions::default();
    if let Some(m) = args.get(3).and_then(|a| a.parse().ok()) {
        options.max_modes = m;
    }
    if let Some(g) = args.get(4).and_then(|a| a.parse().ok()) {
        options.guess_sd = g;
    }
    if let Some(g) = args.get(5).and_then(|a| a.parse().ok()) {
        options.point_sd = g;
    }
    if let Some(g) = args.get(6).and_then(|a| a.parse().ok()) {
        options.free_focal_sd = g;
    }
    let mut rng = Rng::new(seed);
    let names = [
        "true cameras",
        "estimate, guess, length",
        "estimate, guess",
        "estimate, length",
        "estimate",
    ];
    let mut shape = vec![Vec::new(); names.len()];
    let mut size = vec![Vec::new(); names.len()];
    let mut focal = [Vec::new(), Vec::new()];
    let mut angle = Vec::new();
    let mut times = Vec::new();
    let mut unmarkable = 0;
    for person in 0..people {
        let scene = phone_scene(&data, &mut rng, &params);
        if scene.views.front.len() < 6 || scene.views.profile.len() < 6 {
            // Too far round the side: the profile shows the ear and the
            // back of the head; the estimate refuses it.
            unmarkable += 1;
            continue;
        }
        let index = SurfaceIndex::new(&scene.truth_in_model, &data.neutral.triangles);
        let truth_length = {
            let v =
                |n: &str| model.features[model.feature_index(n).expect("feature")].vertex as usize;
            (scene.truth_in_model[v("eye_r_outer")] - scene.truth_in_model[v("eye_l_outer")]).norm()
        };
        let mut measure = |k: usize, views: &Views| {
            let a = adapt_with(&model, views, &AdaptOptions::default()).expect("adapts");
            let (e, s) = similarity_error(&scene.truth_in_model, &index, &a.vertices, FACE);
            shape[k].push(e * 10.0);
            size[k].push((s - 1.0).abs() * 100.0);
        };
        measure(0, &scene.views);
        for (k, (guess, length)) in [(true, true), (true, false), (false, true), (false, false)]
            .into_iter()
            .enumerate()
        {
            let truth = [scene.views.rig.front.fx, scene.views.rig.profile.fx];
            let mut g = Rng::new(seed * 1000 + person as u64);
            let cameras = std::array::from_fn(|v| CameraGuess {
                size_px: scene.size_px,
                focal_px: guess.then(|| truth[v] * (0.03 * g.normal()).exp()),
                locked: false,
            });
            let input = EstimateInput {
                mark_sd_px: [NO_OWN_SD; 2],
                marks: [&scene.views.front, &scene.views.profile],
                landmarks: [&[], &[]],
                cameras,
                side: params.side,
                known_length: length.then(|| KnownLength {
                    between: ["eye_r_outer".into(), "eye_l_outer".into()],
                    length: truth_length,
                }),
                rig_per_model: 1.0,
            };
            let t = std::time::Instant::now();
            let est = match estimate_rig(&model, &input, &options) {
                Ok(e) => e,
                Err(e) => {
                    println!("person {person}: {e}");
                    continue;
                }
            };
            times.push(t.elapsed().as_secs_f64() * 1e3);
            if k == 1 || k == 3 {
                if k == 3 {
                    angle.push(est.angle_deg - scene.side_deg);
                }
                for (v, (camera, truth)) in est.cameras.iter().zip(truth).enumerate() {
                    let e = camera.focal_px / truth - 1.0;
                    focal[usize::from(k == 3)].push(100.0 * e);
                    if e.abs() > 0.2 || (guess && e.abs() > 0.06) {
                        println!(
                            "person {person} view {v} guess {guess}: focal {:+.1} % (sd {:.1} %), lenses {:?}, side {:.0} deg, noise {:.1} px, marks {}/{}, angle {:.1}",
                            100.0 * e,
                            100.0 * camera.focal_sd_px / camera.focal_px,
                            scene.lenses_mm,
                            scene.side_deg,
                            scene.noise_px,
                            scene.views.front.len(),
                            scene.views.profile.len(),
                            est.angle_deg
                        );
                    }
                }
            }
            let views = Views {
                rig: est.rig,
                front: scene.views.front.clone(),
                profile: scene.views.profile.clone(),
                landmarks: Default::default(),
                point_sd: Default::default(),
            };
            measure(k + 1, &views);
        }
    }
    println!(
        "{people} people, seed {seed}, {} span; {unmarkable} side photos show under six features (skipped)",
        if off { "off" } else { "in" }
    );
    println!(
        "{:<28} {:>12} {:>10} {:>12} {:>10}",
        "cameras", "shape mm", "max", "size err %", "max"
    );
    for (k, name) in names.iter().enumerate() {
        let (m, x) = mean_max(&shape[k]);
        let (sm, sx) = mean_max(&size[k]);
        println!("{name:<28} {m:>12.3} {x:>10.3} {sm:>12.2} {sx:>10.2}");
    }
    for (k, name) in ["with guess", "without guess"].iter().enumerate() {
        let abs: Vec<f64> = focal[k].iter().map(|v| v.abs()).collect();
        let (m, x) = mean_max(&abs);
        println!("focal error {name}: mean {m:.1} %, max {x:.1} %");
    }
    let abs: Vec<f64> = angle.iter().map(|v| v.abs()).collect();
    let (m, x) = mean_max(&abs);
    println!("angle error (no guess): mean {m:.2} deg, max {x:.2} deg");
    let (m, x) = mean_max(&times);
    println!("estimate time: mean {m:.1} ms, max {x:.1} ms");
}

fn mean_max(v: &[f64]) -> (f64, f64) {
    let n = v.len().max(1) as f64;
    (
        v.iter().sum::<f64>() / n,
        v.iter().copied().fold(0.0, f64::max),
    )
}
