//! `cargo run --release -p xtask -- heads`: the heads made from rendered
//! photos with no marks given, as `face-cli adapt --front --profile` makes
//! them (points found by `face_detect`, both cameras estimated, the
//! adaptation), against the true heads, in mm (and the front camera's focal
//! length and the angle between the views against the true ones); beside
//! them the heads made
//! from exact marks of the same points and of every point a careful user
//! would place. On the people that `landmarks` holds out (its mapping never
//! saw them).
use std::collections::BTreeMap;

use face_core::adapt::{AdaptOptions, VertexMark, Views, adapt_with};
use face_core::calibrate::{CameraGuess, EstimateInput, EstimateOptions, estimate_rig};
use face_core::camera::{Camera, ProfileSide, View};
use face_core::io::exif::focal_px_of_lens;
use face_core::io::ict::{IctData, locate};
use face_core::io::output::shipped_head;
use face_core::io::views::Marks as FileMarks;
use face_core::model::Model;
use face_core::surface::SurfaceIndex;
use face_core::synthetic::{Rng, similarity_error};
use face_detect::FrontPoints;
use nalgebra::{Point2, Point3};

use crate::landmarks::{FACE, PEOPLE, median, p95};
use crate::people::{FIRST_SEED, Person, person};

type Marks = BTreeMap<String, Point2<f64>>;
type Sds = BTreeMap<String, f64>;

/// People measured: the first of those the landmarks' table was measured
/// on, not chosen on.
const HEADS: u64 = 24;

/// The table's rows.
const ROWS: usize = 4;

pub fn run() -> Result<(), String> {
    let dir = locate().ok_or("../shared/data/ict-facekit not found (set FACEADAPT_ICT_DIR)")?;
    let data = IctData::load(&dir).map_err(|e| e.to_string())?;
    let head = shipped_head().map_err(|e| e.to_string())?;
    let model = &head.model;
    let heads = std::env::var("FACEADAPT_HEADS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(HEADS);
    // The first of the people who measure the landmarks (chose nothing).
    let first = PEOPLE / 2;
    // Rows: found points, the same with the landmarks, exact marks of the
    // same points, exact marks of every point; columns: EXIF focal guesses
    // (the truth within 3 %), none.
    let mut shape: [[Vec<f64>; 2]; ROWS] = Default::default();
    let mut size: [[Vec<f64>; 2]; ROWS] = Default::default();
    let mut focals: [[Vec<f64>; 2]; ROWS] = Default::default();
    let mut turns: [[Vec<f64>; 2]; ROWS] = Default::default();
    let mut failed = Vec::new();
    let mut counts = Vec::new();
    let mut guess_rng = Rng::new(77);
    for k in first..first + heads {
        let p = person(&data, k);
        let index = SurfaceIndex::new(&p.scene.truth_in_model, &data.neutral.triangles);
        let truth = p.cameras().map(|c| c.fx);
        let exif = truth.map(|f| f * (0.03 * guess_rng.normal()).exp());
        let front = match face_detect::front(p.front_photo.clone()) {
            Ok(front) => front,
            Err(e) => {
                failed.push(format!("person {}: front: {e}", FIRST_SEED + k));
                continue;
            }
        };
        for (g, focal) in [Some(exif), None].into_iter().enumerate() {
            let profile_focal =
                focal.map_or_else(|| focal_px_of_lens(43.267, p.scene.size_px), |f| f[1]);
            let Found {
                marks: found,
                sds: found_sd,
                side,
                ear,
            } = match found_marks(&p, &front, model, profile_focal) {
                Ok(found) => found,
                Err(e) => {
                    failed.push(format!("person {}: {e}", FIRST_SEED + k));
                    continue;
                }
            };
            if g == 0 {
                counts.push([found[0].len(), found[1].len(), front.landmarks.len()]);
            }
            let same = [0, 1].map(|v| exact(&p, model, found[v].keys(), v));
            let all = [0, 1].map(|v| {
                let names = model.features.iter().map(|f| &f.name);
                exact(&p, model, names.filter(|n| sees(&p, model, n, v)), v)
            });
            let found_sd = [&found_sd[0], &found_sd[1]];
            let rows = [
                (
                    FileMarks {
                        point_sd: found_sd,
                        ..points(&found)
                    },
                    side,
                ),
                (
                    FileMarks {
                        point_sd: found_sd,
                        landmarks: [&front.landmarks, &ear],
                        ..points(&found)
                    },
                    side,
                ),
                (points(&same), p.side),
                (points(&all), p.side),
            ];
            for (row, (marks, side)) in rows.into_iter().enumerate() {
                match head_error(model, &p, &index, marks, side, focal) {
                    Ok((e, s, f, t)) => {
                        focals[row][g].push(100.0 * f);
                        turns[row][g].push(t);
                        shape[row][g].push(10.0 * e);
                        size[row][g].push(100.0 * (s - 1.0).abs());
                    }
                    Err(e) => failed.push(format!("person {} row {row}: {e}", FIRST_SEED + k)),
                }
            }
        }
        eprintln!("person {}: done", FIRST_SEED + k);
    }
    let rows = [
        "points found, without the landmarks",
        "points found and the landmarks (`face-cli adapt --front --profile`)",
        "the same points, marked exactly",
        "every point a careful user places, marked exactly",
    ];
    println!(
        "| marks | EXIF focal: shape median | p95 | size error median | front focal error median | angle error median | p95 | no EXIF: shape median | p95 | size error median | front focal error median | angle error median | p95 |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for (r, name) in rows.iter().enumerate() {
        let cell = |g: usize| {
            format!(
                "{:.2} mm | {:.2} mm | {:.1} % | {:.1} % | {:.1}° | {:.1}° |",
                median(shape[r][g].clone()),
                p95(shape[r][g].clone()),
                median(size[r][g].clone()),
                median(focals[r][g].clone()),
                median(turns[r][g].clone()),
                p95(turns[r][g].clone())
            )
        };
        println!("| {name} | {} {}", cell(0), cell(1));
    }
    let mean =
        |v: usize| counts.iter().map(|c| c[v] as f64).sum::<f64>() / counts.len().max(1) as f64;
    println!(
        "\npeople: {} (seeds {}..{}); points found per person: {:.1} frontal, {:.1} profile, {:.1} landmarks; failures: {}",
        heads,
        FIRST_SEED + first,
        FIRST_SEED + first + heads - 1,
        mean(0),
        mean(1),
        mean(2),
        failed.len()
    );
    for f in failed {
        println!("- {f}");
    }
    Ok(())
}

/// What `face_detect` finds in both photos.
struct Found {
    /// The points.
    marks: [Marks; 2],
    /// Their deviations.
    sds: [Sds; 2],
    /// The side the profile shows.
    side: ProfileSide,
    /// The profile's landmarks (the ear).
    ear: Vec<VertexMark>,
}

/// What `face_detect` finds in both photos (`front` in the frontal one).
fn found_marks(
    p: &Person,
    front: &FrontPoints,
    model: &Model,
    profile_focal: f64,
) -> Result<Found, String> {
    let known = |m: &BTreeMap<String, face_detect::Found>| -> Vec<(String, face_detect::Found)> {
        (m.iter().filter(|(n, _)| model.feature_index(n).is_some()))
            .map(|(n, f)| (n.clone(), *f))
            .collect()
    };
    let pixels = |m| -> Marks { known(m).into_iter().map(|(n, f)| (n, f.at)).collect() };
    let sds = |m| -> Sds { known(m).into_iter().map(|(n, f)| (n, f.sd_px())).collect() };
    let profile = face_detect::profile(
        p.profile_photo.clone(),
        model,
        &model.mesh.positions,
        profile_focal,
        None,
        true,
    )
    .map_err(|e| format!("profile: {e}"))?;
    Ok(Found {
        marks: [pixels(&front.points), pixels(&profile.points)],
        sds: [sds(&front.points), sds(&profile.points)],
        side: profile.side,
        ear: profile.landmarks,
    })
}

/// The marks of both photos, with no deviations of their own.
fn points(m: &[Marks; 2]) -> FileMarks<'_> {
    FileMarks::points([&m[0], &m[1]])
}

/// The true vertices photo `v` shows and its camera.
fn shown(p: &Person, v: usize) -> (&[Point3<f64>], Camera) {
    let cams = p.cameras();
    if v == 0 {
        (&p.turned, cams[0])
    } else {
        (&p.scene.truth_in_rig, cams[1])
    }
}

/// Whether photo `v` shows feature `name`: every frontal feature in the
/// frontal photo, the scene's marks in the profile.
fn sees(p: &Person, model: &Model, name: &str, v: usize) -> bool {
    match v {
        0 => model
            .feature_index(name)
            .is_some_and(|i| model.features[i].visible(View::Front, p.side)),
        _ => p.scene.views.profile.contains_key(name),
    }
}

/// Exact marks of `names` in photo `v`.
fn exact<'a>(
    p: &Person,
    model: &Model,
    names: impl Iterator<Item = &'a String>,
    v: usize,
) -> Marks {
    let (points, cam) = shown(p, v);
    names
        .filter_map(|n| {
            let f = &model.features[model.feature_index(n)?];
            Some((n.clone(), cam.project(&points[f.vertex as usize])?))
        })
        .collect()
}

/// The shape error (cm), size ratio, front focal length's log error and
/// the angle between the views' error (degrees) of the head adapted to
/// `marks`, both cameras estimated from them.
fn head_error(
    model: &Model,
    p: &Person,
    index: &SurfaceIndex,
    marks: FileMarks<'_>,
    side: ProfileSide,
    focal: Option<[f64; 2]>,
) -> Result<(f64, f64, f64, f64), String> {
    let input = EstimateInput {
        marks: marks.points,
        mark_sd_px: marks.point_sd,
        landmarks: marks.landmarks,
        cameras: std::array::from_fn(|v| CameraGuess {
            size_px: p.scene.size_px,
            focal_px: focal.map(|f| f[v]),
            locked: false,
        }),
        side,
        known_length: None,
        rig_per_model: 1.0,
    };
    let est =
        estimate_rig(model, &input, &EstimateOptions::default()).map_err(|e| e.to_string())?;
    let views = Views {
        rig: est.rig,
        front: marks.points[0].clone(),
        profile: marks.points[1].clone(),
        landmarks: marks.landmarks.map(<[_]>::to_vec),
        point_sd: [marks.point_sd[0].clone(), marks.point_sd[1].clone()],
    };
    let options = AdaptOptions {
        one_photo_head: est.one_photo_head(),
        ..Default::default()
    };
    let a = adapt_with(model, &views, &options).map_err(|e| e.to_string())?;
    let (e, s) = similarity_error(&p.scene.truth_in_model, index, &a.vertices, FACE);
    let focal = (est.rig.front.fx / p.cameras()[0].fx).ln().abs();
    Ok((e, s, focal, (est.angle_deg - p.views_deg).abs()))
}
