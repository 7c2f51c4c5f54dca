//! `cargo run --release -p xtask -- landmarks`: measures which weighted
//! mean of MediaPipe's 468 landmarks, moved by which offset, gives each
//! frontal feature of the vocabulary, and how well the profile's outline
//! places its points, on rendered synthetic people whose feature pixels
//! are known.
//! Half of the people choose the landmarks and offsets; the other half
//! measure the errors. Writes `crates/face-detect/src/mapping.json` and
//! prints the table for `docs/accuracy.md`.
use std::fmt::Write as _;
use std::path::Path;

use face_core::camera::{ProfileSide, View};
use face_core::io::ict::{IctData, locate};
use face_core::io::output::shipped_head;
use face_core::io::write::write_atomic;
use face_core::model::Model;
use face_detect::features::{Blend, EarTie, FeatureMap, MAX_P95, Mapping, Measured, Tie};
use face_detect::profile::MIN_EAR_CONTRAST;
use face_detect::sampling::Pyramid;
use nalgebra::{Point2, Point3, Vector3};

use crate::people::{FIRST_SEED, person};

/// People measured; the first half choose, the second half measure.
pub const PEOPLE: u64 = 144;
/// One person's measurements.
struct Sample {
    /// Per frontal feature (the model's order): the residual of every
    /// landmark in the detected face's frame, eye spans; and the true eye
    /// span over the detected one.
    front: Option<(Vec<Vec<[f64; 2]>>, f64)>,
    /// Per profile feature: where it is, as found before its measured
    /// offset.
    profile: Vec<ProfileSample>,
    /// The 468 landmarks and the face's vertices ([`FACE`]) as the frontal
    /// photo shows them, in the detected face's frame (eye spans).
    dense: Option<[Vec<[f64; 2]>; 2]>,
    /// The ear the profile shows, where one was found.
    ear: Option<EarSample>,
    /// The 468 landmarks found directly and on the mirrored crop (put
    /// back), in eye spans: where a landmark's mirror twin is.
    twins: Option<[Vec<[f64; 3]>; 2]>,
}

/// The ear found in a profile photo.
struct EarSample {
    side: ProfileSide,
    /// Its distance from each of [`ear_vertices`] of its side, true eye spans.
    distances: Vec<f64>,
}

/// A profile feature as the outline and layout place it.
struct ProfileSample {
    name: String,
    /// The true point less the found one (before the feature's offset), in
    /// the eye spans the outline gives, x towards the face's front.
    residual: [f64; 2],
    /// That eye span over the true one.
    span_ratio: f64,
    /// Placed on the outline (else laid out: it takes no offset).
    on_outline: bool,
}

impl ProfileSample {
    /// The error, true eye spans, with `offset` added to the found point
    /// where it is on the outline.
    fn error(&self, offset: [f64; 2]) -> f64 {
        let offset = if self.on_outline { offset } else { [0.0; 2] };
        dist(self.residual, offset) * self.span_ratio
    }
}

/// The face's vertices (the ICT face area), which landmarks are tied to.
pub const FACE: std::ops::Range<usize> = 0..9409;

pub fn run() -> Result<(), String> {
    let dir = locate().ok_or("../shared/data/ict-facekit not found (set FACEADAPT_ICT_DIR)")?;
    let data = IctData::load(&dir).map_err(|e| e.to_string())?;
    let head = shipped_head().map_err(|e| e.to_string())?;
    let model = &head.model;
    let front_features: Vec<usize> = (0..model.features.len())
        .filter(|&i| model.features[i].visible(View::Front, ProfileSide::Right))
        .collect();
    let mut samples = Vec::new();
    let ears = [ProfileSide::Right, ProfileSide::Left].map(|side| ear_vertices(model, side));
    let people = std::env::var("FACEADAPT_PEOPLE")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(PEOPLE);
    for seed in 0..people {
        let person = person(&data, seed);
        let (scene, side, turned) = (&person.scene, person.side, &person.turned);
        let [front_cam, profile_cam] = person.cameras();
        let size = scene.size_px;
        let pyramid = Pyramid::new(person.front_photo.clone());
        let face = face_detect::face::find_face(&pyramid).ok();
        // The twins from one direct and one mirrored run on the face's
        // square (not its landmarks, which the built table averaged).
        let twins = face.as_ref().and_then(|face| {
            let run = |mirrored| face_detect::face::landmarks(&pyramid, &face.square, mirrored);
            let ((direct, _), (mirrored, _)) = (run(false).ok()?, run(true).ok()?);
            let span = face.eye_span();
            let at = |p: &Point3<f64>| [p.x / span, p.y / span, p.z / span];
            Some([
                direct.iter().map(at).collect(),
                mirrored.iter().map(at).collect(),
            ])
        });
        let dense = face.as_ref().map(|face| {
            let (x, y) = face.axes();
            let span = face.eye_span();
            let frame = |p: Point2<f64>| {
                let d = p - face.at(0);
                [d.dot(&x) / span, d.dot(&y) / span]
            };
            let landmarks = (0..face.landmarks.len())
                .map(|k| frame(face.at(k)))
                .collect();
            let vertices = turned[FACE]
                .iter()
                .map(|v| frame(front_cam.project(v).unwrap_or_default()))
                .collect();
            [landmarks, vertices]
        });
        let front = face.map(|face| {
            let (x, y) = face.axes();
            let span = face.eye_span();
            let truth_px = |v: u32| front_cam.project(&turned[v as usize]).unwrap_or_default();
            let eyes = |n: &str| {
                model
                    .features
                    .iter()
                    .find(|f| f.name == n)
                    .map(|f| truth_px(f.vertex))
            };
            let true_span = match (eyes("eye_r_outer"), eyes("eye_l_outer")) {
                (Some(a), Some(b)) => (b - a).norm(),
                _ => span,
            };
            let residuals = front_features
                .iter()
                .map(|&i| {
                    let t = truth_px(model.features[i].vertex);
                    (0..face.landmarks.len())
                        .map(|k| {
                            let d = t - face.at(k);
                            [d.dot(&x) / span, d.dot(&y) / span]
                        })
                        .collect()
                })
                .collect();
            (residuals, true_span / span)
        });
        let depth = {
            let c = scene
                .truth_in_rig
                .iter()
                .fold(Vector3::zeros(), |s, p| s + p.coords)
                / scene.truth_in_rig.len() as f64;
            profile_cam.point_in_camera(&Point3::from(c)).z
        };
        let eye = |n: &str| {
            model
                .features
                .iter()
                .find(|f| f.name == n)
                .map(|f| scene.truth_in_model[f.vertex as usize])
        };
        let eye_span_px = match (eye("eye_r_outer"), eye("eye_l_outer")) {
            (Some(a), Some(b)) => profile_cam.fx * (b - a).norm() / depth,
            _ => 1.0,
        };
        let mut ear = None;
        let profile: Vec<ProfileSample> = face_detect::profile::profile_points(
            &Pyramid::new(person.profile_photo.clone()),
            model,
            &model.mesh.positions,
            profile_cam.fx,
            Some(side),
            true,
        )
        .map(|found| {
            ear = found
                .ear
                .filter(|e| e.contrast >= MIN_EAR_CONTRAST)
                .map(|e| {
                    let distances = ears[(side == ProfileSide::Left) as usize]
                        .iter()
                        .map(|&v| {
                            let t = profile_cam.project(&scene.truth_in_rig[v as usize]);
                            t.map_or(f64::INFINITY, |t| (t - e.at).norm() / eye_span_px)
                        })
                        .collect();
                    EarSample { side, distances }
                });
            if std::env::var_os("FACEADAPT_SAVE_PHOTOS").is_some() {
                let mut img = person.profile_photo.clone();
                for (name, p) in &found.points {
                    let f = model.features.iter().find(|f| &f.name == name);
                    let t =
                        f.and_then(|f| profile_cam.project(&scene.truth_in_rig[f.vertex as usize]));
                    for (q, c) in [(Some(p.at), [255, 0, 0]), (t, [0, 255, 0])] {
                        let Some(q) = q else { continue };
                        for d in -6i64..=6 {
                            for (x, y) in
                                [(q.x as i64 + d, q.y as i64), (q.x as i64, q.y as i64 + d)]
                            {
                                if x >= 0 && y >= 0 && (x as u32) < size[0] && (y as u32) < size[1]
                                {
                                    img.put_pixel(x as u32, y as u32, image::Rgb(c));
                                }
                            }
                        }
                    }
                }
                let dir = std::env::temp_dir().join(format!("landmarks-{seed}"));
                std::fs::create_dir_all(&dir).ok();
                img.save(dir.join("profile-found.png")).ok();
            }
            let forward = match found.side {
                ProfileSide::Right => 1.0,
                ProfileSide::Left => -1.0,
            };
            let span = found.eye_span_px;
            found
                .points
                .iter()
                .filter_map(|(name, p)| {
                    let f = model.features.iter().find(|f| &f.name == name)?;
                    let t = profile_cam.project(&scene.truth_in_rig[f.vertex as usize])?;
                    // The offset the build's mapping added, taken back off.
                    let on_outline = found.on_outline.contains(name);
                    let applied = if on_outline {
                        profile_offset(name)
                    } else {
                        [0.0; 2]
                    };
                    let d = (t - p.at) / span;
                    Some(ProfileSample {
                        name: name.clone(),
                        residual: [forward * d.x + applied[0], d.y + applied[1]],
                        span_ratio: span / eye_span_px,
                        on_outline,
                    })
                })
                .collect()
        })
        .unwrap_or_else(|e| {
            eprintln!("person {seed}: profile: {e}");
            Vec::new()
        });
        eprintln!(
            "person {seed}: front {}, profile {} points",
            front.is_some(),
            profile.len()
        );
        if std::env::var_os("FACEADAPT_SAVE_PHOTOS").is_some() {
            let dir = std::env::temp_dir().join(format!("landmarks-{seed}"));
            std::fs::create_dir_all(&dir).ok();
            person.profile_photo.save(dir.join("profile.png")).ok();
        }
        samples.push(Sample {
            front,
            profile,
            dense,
            ear,
            twins,
        });
    }
    let (choose, measure) = samples.split_at(samples.len() / 2);
    let mut features = Vec::new();
    let mut table = String::new();
    let missed = samples.iter().filter(|s| s.front.is_none()).count();
    writeln!(
        table,
        "| feature | landmarks (weight) | frontal median | frontal p95 | profile median | profile p95 |\n|---|---|---|---|---|---|"
    )
    .ok();
    let mut profile = Vec::new();
    let offsets = profile_offsets(choose);
    for (j, &i) in front_features.iter().enumerate() {
        let name = &model.features[i].name;
        let picks: Vec<&Vec<[f64; 2]>> = choose
            .iter()
            .filter_map(|s| s.front.as_ref().map(|f| &f.0[j]))
            .collect();
        let Some((blend, offset)) = blend(&picks) else {
            continue;
        };
        // Errors on the held-out people, in detected eye spans (for the
        // confidence) and in true eye spans (the docs' figure).
        let held: Vec<(f64, f64)> = measure
            .iter()
            .filter_map(|s| s.front.as_ref())
            .map(|(r, true_over_detected)| {
                let e = dist(mixed(&r[j], &blend), offset);
                (e, e / true_over_detected)
            })
            .collect();
        let detected: Vec<f64> = held.iter().map(|h| h.0).collect();
        let truth: Vec<f64> = held.iter().map(|h| h.1).collect();
        features.push(FeatureMap {
            name: name.clone(),
            blend: blend.clone(),
            offset,
            median: round(median(detected.clone())),
            p95: round(p95(detected)),
        });
        // The heaviest three (`blend` is sorted by weight).
        let main: Vec<String> = blend
            .iter()
            .take(3)
            .map(|(k, w)| format!("{k} ({w:.2})"))
            .collect();
        let _ = write!(
            table,
            "| {name} | {} | {:.1} % | {:.1} % |",
            main.join(", "),
            100.0 * median(truth.clone()),
            100.0 * p95(truth)
        );
        let prof = offsets
            .iter()
            .find(|m| &m.name == name)
            .map_or(Vec::new(), |m| profile_errors(measure, name, m.offset));
        if prof.is_empty() {
            let _ = writeln!(table, " | |");
        } else {
            let _ = writeln!(
                table,
                " {:.1} % | {:.1} % |",
                100.0 * median(prof.clone()),
                100.0 * p95(prof)
            );
        }
    }
    // Profile-only features.
    for m in &offsets {
        let (name, held) = (&m.name, profile_errors(measure, &m.name, m.offset));
        if held.is_empty() {
            continue;
        }
        profile.push(Measured {
            name: name.clone(),
            median: round(median(held.clone())),
            p95: round(p95(held.clone())),
            offset: m.offset,
        });
        if !features.iter().any(|f| &f.name == name) {
            let _ = writeln!(
                table,
                "| {name} | | | | {:.1} % | {:.1} % |",
                100.0 * median(held.clone()),
                100.0 * p95(held)
            );
        }
    }
    let feature_vertices: Vec<u32> = model.features.iter().map(|f| f.vertex).collect();
    let ties = ties(choose, measure, &feature_vertices);
    let ear = ear_tie(model, choose, measure);
    let mirror = mirror(choose);
    let built = &face_detect::features::mapping().mirror;
    if &mirror != built {
        eprintln!(
            "the landmarks' mirror twins differ from the build's in {} places: build and run again",
            (0..mirror.len())
                .filter(|&k| built.get(k) != Some(&mirror[k]))
                .count()
        );
    }
    if let Some(t) = &ear {
        let found = samples.iter().filter(|s| s.ear.is_some()).count();
        let _ = writeln!(
            table,
            "\nthe ear, tied to vertices {} (right) and {} (left): found on {found} of {} profiles; median error {:.1} %, 95th percentile {:.1} % of the eye span",
            t.right,
            t.left,
            samples.len(),
            100.0 * t.median,
            100.0 * t.p95
        );
    }
    let _ = writeln!(
        table,
        "\nlandmarks tied to a vertex: {}; their median error: median {:.1} %, 95th percentile {:.1} % of the eye span",
        ties.len(),
        100.0 * median(ties.iter().map(|t| t.median).collect()),
        100.0 * p95(ties.iter().map(|t| t.median).collect()),
    );
    let mapping = Mapping {
        format: "faceadapt-landmarks/2".into(),
        measured_on: format!(
            "{PEOPLE} synthetic phone-photographed people (seeds {FIRST_SEED}..{}), rendered by face_core::synthetic::photo with varied skin, light, background, size and a head turned up to 15 degrees; landmarks and offsets chosen on the first half, errors (eye spans) measured on the second; `cargo run --release -p xtask -- landmarks`",
            FIRST_SEED + PEOPLE - 1
        ),
        features,
        profile,
        ties,
        ear,
        mirror,
    };
    let json = serde_json::to_string_pretty(&mapping).map_err(|e| e.to_string())? + "\n";
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    // The shipped table is measured on clean photos of the bald only.
    if crate::people::grain().is_none() && !crate::people::hairy() {
        write_atomic(
            &root.join("crates/face-detect/src/mapping.json"),
            json.as_bytes(),
        )
        .map_err(|e| e.to_string())?;
    } else {
        eprintln!("with grain or hair: the table is printed, mapping.json left as it is");
    }
    println!("{table}\nfrontal faces missed: {missed} of {PEOPLE}");
    Ok(())
}

/// Each landmark's mirror twin: the landmarks paired off (a midline one
/// with itself) greedily by how near, summed over the choosing faces, each
/// is to where the mirrored crop puts the other (both ways, with the
/// network's depth), nearest first.
fn mirror(choose: &[Sample]) -> Vec<usize> {
    let runs: Vec<&[Vec<[f64; 3]>; 2]> = choose.iter().filter_map(|s| s.twins.as_ref()).collect();
    let n = runs.first().map_or(0, |r| r[0].len());
    let cost = |k: usize, j: usize| -> f64 {
        runs.iter()
            .map(|[direct, mirrored]| {
                let d =
                    |a: [f64; 3], b: [f64; 3]| (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>();
                d(direct[k], mirrored[j]) + d(direct[j], mirrored[k])
            })
            .sum()
    };
    let mut pairs: Vec<(f64, usize, usize)> = (0..n)
        .flat_map(|k| (k..n).map(move |j| (k, j)))
        .map(|(k, j)| (cost(k, j), k, j))
        .collect();
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut twin = vec![usize::MAX; n];
    for (_, k, j) in pairs {
        if twin[k] == usize::MAX && twin[j] == usize::MAX {
            (twin[k], twin[j]) = (j, k);
        }
    }
    twin
}

/// The ear's vertices on `side` of the shipped head: those more than
/// 7.8 cm from its midline between 2 cm below and 7 cm above the nose
/// tip's height, 5 cm behind to 3 cm before the ear's middle (its pinna).
fn ear_vertices(model: &Model, side: ProfileSide) -> Vec<u32> {
    let out = match side {
        ProfileSide::Right => -1.0,
        ProfileSide::Left => 1.0,
    };
    let g = &model.mesh.positions;
    (0..g.len() as u32)
        .filter(|&i| {
            let p = g[i as usize];
            out * p.x > 7.8 && (-2.0..7.0).contains(&p.y) && (-5.0..3.0).contains(&p.z)
        })
        .collect()
}

/// The ear's tie: per side, of [`ear_vertices`], the one nearest the ear
/// found (the smallest median distance on the people of `choose`), and
/// the errors that leaves on `measure`.
fn ear_tie(model: &Model, choose: &[Sample], measure: &[Sample]) -> Option<EarTie> {
    let on = |set: &[Sample], side: ProfileSide, k: usize| -> Vec<f64> {
        set.iter()
            .filter_map(|s| s.ear.as_ref().filter(|e| e.side == side))
            .map(|e| e.distances[k])
            .collect()
    };
    let pick = |side: ProfileSide| {
        let vertices = ear_vertices(model, side);
        let k = (0..vertices.len())
            .min_by(|&a, &b| median(on(choose, side, a)).total_cmp(&median(on(choose, side, b))))?;
        Some((vertices[k], on(measure, side, k)))
    };
    let (right, mut held) = pick(ProfileSide::Right)?;
    let (left, more) = pick(ProfileSide::Left)?;
    held.extend(more);
    (!held.is_empty()).then(|| EarTie {
        right,
        left,
        median: round(median(held.clone())),
        p95: round(p95(held)),
    })
}

/// Landmarks a feature may be blended from: of those within [`NEAR`] of
/// it, those whose own offset leaves the smallest median errors on the
/// people that choose.
const CANDIDATES: usize = 40;

/// How near a landmark must lie to a feature to be blended into it, eye
/// spans (the median over the people that choose): a landmark far off
/// moves with other parts of the face (an open mouth, a raised brow).
/// Held out, 0.2 gives within 0.04 points of no bound at all. Where
/// fewer than three lie so near (the head's top), the three nearest.
const NEAR: f64 = 0.2;

/// A feature's landmarks and weights, and its offset (eye spans), from
/// `picks`: per person that chooses, the feature's residual from every
/// landmark (the true point less the landmark, in the detected face's
/// frame). The weights are positive and sum to 1, so the blend lies among
/// its landmarks and a landmark's own noise is never amplified; they
/// are those that make the blended residual vary least from person to
/// person (the least squares on the simplex of [`CANDIDATES`] landmarks),
/// and the offset is its mean.
fn blend(picks: &[&Vec<[f64; 2]>]) -> Option<(Blend, [f64; 2])> {
    let first = picks.first()?;
    // Per landmark: its median residual (where the feature lies from it)
    // and the median error that leaves.
    let single = |k: usize| {
        let offset = [0, 1].map(|c| median(picks.iter().map(|r| r[k][c]).collect()));
        let error = median(picks.iter().map(|r| dist(r[k], offset)).collect());
        (k, dist(offset, [0.0; 2]), error)
    };
    let all: Vec<(usize, f64, f64)> = (0..first.len()).map(single).collect();
    let mut order: Vec<(usize, f64, f64)> = all.iter().copied().filter(|a| a.1 < NEAR).collect();
    if order.len() < 3 {
        order = all;
        order.sort_by(|a, b| a.1.total_cmp(&b.1));
        order.truncate(3);
    }
    order.sort_by(|a, b| a.2.total_cmp(&b.2));
    let ks: Vec<usize> = order.iter().take(CANDIDATES).map(|o| o.0).collect();
    // The residuals' covariance over the people, summed over both axes:
    // the blended residual's variance is w' C w.
    let n = picks.len() as f64;
    let mean: Vec<[f64; 2]> = ks
        .iter()
        .map(|&k| [0, 1].map(|c| picks.iter().map(|r| r[k][c]).sum::<f64>() / n))
        .collect();
    let c = nalgebra::DMatrix::from_fn(ks.len(), ks.len(), |a, b| {
        picks
            .iter()
            .map(|r| {
                (0..2)
                    .map(|i| (r[ks[a]][i] - mean[a][i]) * (r[ks[b]][i] - mean[b][i]))
                    .sum::<f64>()
            })
            .sum::<f64>()
            / n
    });
    let mut w = nalgebra::DVector::zeros(ks.len());
    w[0] = 1.0;
    // Projected gradient descent, its step from the largest eigenvalue.
    let top = c.symmetric_eigenvalues().max().max(1e-12);
    for _ in 0..20_000 {
        let step = &w - &c * &w / top;
        w = on_simplex(step);
    }
    if ks.is_empty() {
        return None;
    }
    let mut blend: Blend = ks
        .iter()
        .zip(w.iter())
        .filter(|(_, w)| **w >= 1e-3)
        .map(|(&k, &w)| (k, w))
        .collect();
    if blend.is_empty() {
        return None;
    }
    let total: f64 = blend.iter().map(|b| b.1).sum();
    for b in &mut blend {
        b.1 = round(b.1 / total);
    }
    // Rounded, the largest takes what makes them sum to 1.
    blend.sort_by(|a, b| b.1.total_cmp(&a.1));
    let rest: f64 = blend[1..].iter().map(|b| b.1).sum();
    blend[0].1 = 1.0 - rest;
    let blended: Vec<[f64; 2]> = picks.iter().map(|r| mixed(r, &blend)).collect();
    let offset = [0, 1].map(|c| round(blended.iter().map(|r| r[c]).sum::<f64>() / n));
    Some((blend, offset))
}

/// A feature's residual from the weighted mean of `blend`'s landmarks,
/// given its `residuals` from every landmark.
fn mixed(residuals: &[[f64; 2]], blend: &[(usize, f64)]) -> [f64; 2] {
    blend.iter().fold([0.0; 2], |s, &(k, w)| {
        [s[0] + w * residuals[k][0], s[1] + w * residuals[k][1]]
    })
}

/// The point of the simplex (positive, summing to 1) nearest to `v`
/// (Duchi, Shalev-Shwartz, Singer and Chandra 2008).
fn on_simplex(v: nalgebra::DVector<f64>) -> nalgebra::DVector<f64> {
    let mut sorted: Vec<f64> = v.iter().copied().collect();
    sorted.sort_by(|a, b| b.total_cmp(a));
    let mut sum = 0.0;
    let mut theta = 0.0;
    for (i, &s) in sorted.iter().enumerate() {
        sum += s;
        let t = (sum - 1.0) / (i + 1) as f64;
        if s - t > 0.0 {
            theta = t;
        }
    }
    v.map(|x| (x - theta).max(0.0))
}

/// Per profile feature found on some photo (by name), the offset the
/// people of `choose` give it where the outline placed it: the
/// componentwise median of those residuals, or zero where that does not
/// make their median error smaller. `median` and `p95` are left zero.
fn profile_offsets(choose: &[Sample]) -> Vec<Measured> {
    let mut names: Vec<&str> = choose
        .iter()
        .flat_map(|s| s.profile.iter().map(|p| p.name.as_str()))
        .collect();
    names.sort();
    names.dedup();
    names
        .into_iter()
        .map(|name| {
            let found: Vec<&ProfileSample> = choose
                .iter()
                .flat_map(|s| s.profile.iter().filter(|p| p.name == name && p.on_outline))
                .collect();
            let offset = [0, 1].map(|c| median(found.iter().map(|p| p.residual[c]).collect()));
            let error = |o: [f64; 2]| median(found.iter().map(|p| p.error(o)).collect());
            let offset = if !found.is_empty() && error(offset) < error([0.0; 2]) {
                offset.map(|o| (o * 1e4).round() / 1e4)
            } else {
                [0.0; 2]
            };
            Measured {
                name: name.to_string(),
                median: 0.0,
                p95: 0.0,
                offset,
            }
        })
        .collect()
}

/// The errors of profile feature `name` on the people of `set`, in true
/// eye spans, with `offset` added.
fn profile_errors(set: &[Sample], name: &str, offset: [f64; 2]) -> Vec<f64> {
    set.iter()
        .flat_map(|s| s.profile.iter().filter(|p| p.name == name))
        .map(|p| p.error(offset))
        .collect()
}

/// The offset this build's mapping adds to profile feature `name`.
fn profile_offset(name: &str) -> [f64; 2] {
    face_detect::features::mapping()
        .profile
        .iter()
        .find(|m| m.name == name)
        .map_or([0.0; 2], |m| m.offset)
}

/// Each landmark tied to the face's vertex it lands nearest to on the
/// people of `choose` (the smallest median distance), with its errors on
/// `measure`; none to a feature's vertex (the feature is there already),
/// nor where the 95th percentile exceeds [`MAX_P95`].
fn ties(choose: &[Sample], measure: &[Sample], feature_vertices: &[u32]) -> Vec<Tie> {
    let chosen: Vec<&[Vec<[f64; 2]>; 2]> = choose.iter().filter_map(|s| s.dense.as_ref()).collect();
    let held: Vec<&[Vec<[f64; 2]>; 2]> = measure.iter().filter_map(|s| s.dense.as_ref()).collect();
    let Some(first) = chosen.first() else {
        return Vec::new();
    };
    let errors = |set: &[&[Vec<[f64; 2]>; 2]], k: usize, v: usize| -> Vec<f64> {
        set.iter().map(|d| dist(d[0][k], d[1][v])).collect()
    };
    (0..first[0].len())
        .filter_map(|k| {
            // Candidates: the vertices near the landmark on the first person.
            let vertex = (0..first[1].len())
                .filter(|&v| dist(first[0][k], first[1][v]) < 0.2)
                .filter(|&v| !feature_vertices.contains(&(v as u32)))
                .map(|v| (v, median(errors(&chosen, k, v))))
                .min_by(|a, b| a.1.total_cmp(&b.1))?
                .0;
            let e = errors(&held, k, vertex);
            let tie = Tie {
                landmark: k,
                vertex: vertex as u32,
                median: round(median(e.clone())),
                p95: round(p95(e)),
            };
            (tie.p95 <= MAX_P95).then_some(tie)
        })
        .collect()
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    Point2::from(a)
        .coords
        .metric_distance(&Point2::from(b).coords)
}

pub fn median(mut v: Vec<f64>) -> f64 {
    quantile(&mut v, 0.5)
}

pub fn p95(mut v: Vec<f64>) -> f64 {
    quantile(&mut v, 0.95)
}

fn quantile(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

fn round(x: f64) -> f64 {
    (x * 1e4).round() / 1e4
}
