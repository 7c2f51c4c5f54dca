//! Both cameras estimated from the marks of phone-like photos of
//! truth-known synthetic people (`../shared/data/ict-facekit`; each test
//! skips without it): shape and size against the truth, no wrong minimum
//! over 200 cases, a warm re-estimate, and degenerate input refused.
// Test code: a failed unwrap is a failed test.
#![allow(clippy::unwrap_used, clippy::expect_used)]
use std::collections::BTreeMap;
use std::sync::OnceLock;

use face_core::adapt::{AdaptOptions, VertexMark, Views, Warning, adapt_with};
use face_core::calibrate::{
    CameraGuess, EstimateError, EstimateInput, EstimateOptions, EstimateWarning, KnownLength,
    NO_OWN_SD, RigEstimate, SizeSource, estimate_rig, reestimate,
};
use face_core::camera::View;
use face_core::io::ict::{IctData, locate};
use face_core::io::output::shipped_head;
use face_core::io::resolve::focal_guesses;
use face_core::io::views::read_views;
use face_core::model::Model;
use face_core::surface::SurfaceIndex;
use face_core::synthetic::{
    DEFAULT_LAYOUT, PhoneParams, PhoneScene, Rng, SHIPPED_MODES, ict_model_with_modes, phone_scene,
    similarity_error,
};
use nalgebra::Point2;
use std::path::Path;

struct Fixture {
    data: IctData,
    model: Model,
}

fn fixture() -> Option<&'static Fixture> {
    static FIXTURE: OnceLock<Option<Fixture>> = OnceLock::new();
    let f = FIXTURE.get_or_init(|| {
        let data = IctData::load(&locate()?).expect("the ICT data loads");
        let model = ict_model_with_modes(&data, DEFAULT_LAYOUT, SHIPPED_MODES).expect("model");
        Some(Fixture { data, model })
    });
    if f.is_none() {
        eprintln!("skipped: ../shared/data/ict-facekit not found (set FACEADAPT_ICT_DIR)");
    }
    f.as_ref()
}

const FACE: std::ops::Range<usize> = 0..9409;

fn true_focal(scene: &PhoneScene) -> [f64; 2] {
    [scene.views.rig.front.fx, scene.views.rig.profile.fx]
}

/// The input for `scene`'s marks `marks`, with focal guesses (the truth
/// within about 3 %, as EXIF gives them) or none, and the outer eye
/// corners' true distance or none.
fn input<'a>(
    scene: &PhoneScene,
    marks: [&'a BTreeMap<String, Point2<f64>>; 2],
    guess: Option<&mut Rng>,
    length: bool,
) -> EstimateInput<'a> {
    let truth = true_focal(scene);
    let guesses = match guess {
        Some(rng) => truth.map(|f| Some(f * (0.03 * rng.normal()).exp())),
        None => [None, None],
    };
    let v = |name: &str| {
        let fx = fixture().unwrap();
        fx.model.features[fx.model.feature_index(name).unwrap()].vertex as usize
    };
    EstimateInput {
        mark_sd_px: [NO_OWN_SD; 2],
        marks,
        landmarks: [&[], &[]],
        cameras: std::array::from_fn(|k| CameraGuess {
            size_px: scene.size_px,
            focal_px: guesses[k],
            locked: false,
        }),
        side: PhoneParams::default().side,
        known_length: length.then(|| KnownLength {
            between: ["eye_r_outer".into(), "eye_l_outer".into()],
            length: (scene.truth_in_model[v("eye_r_outer")]
                - scene.truth_in_model[v("eye_l_outer")])
            .norm(),
        }),
        rig_per_model: 1.0,
    }
}

fn marks(scene: &PhoneScene) -> [&BTreeMap<String, Point2<f64>>; 2] {
    [&scene.views.front, &scene.views.profile]
}

/// Whether both photos show the six features an estimate needs (from far
/// behind the side, the profile shows the ear and the back of the head).
fn markable(scene: &PhoneScene) -> bool {
    scene.views.front.len() >= 6 && scene.views.profile.len() >= 6
}

#[test]
fn phone_photos_give_the_shape_of_the_true_cameras_and_the_right_size() {
    let Some(fx) = fixture() else { return };
    let mut rng = Rng::new(11);
    let mut guess_rng = Rng::new(12);
    let people = 30;
    // Shape (mm) and size error (fraction): true cameras; estimated with a
    // guess and a known length; estimated from the marks alone.
    let mut shape = [0.0; 3];
    let mut size = [0.0; 3];
    let mut done = 0;
    while done < people {
        let scene = phone_scene(&fx.data, &mut rng, &PhoneParams::default());
        if !markable(&scene) {
            continue;
        }
        done += 1;
        let index = SurfaceIndex::new(&scene.truth_in_model, &fx.data.neutral.triangles);
        let known = estimate_rig(
            &fx.model,
            &input(&scene, marks(&scene), Some(&mut guess_rng), true),
            &EstimateOptions::default(),
        )
        .unwrap();
        let alone = estimate_rig(
            &fx.model,
            &input(&scene, marks(&scene), None, false),
            &EstimateOptions::default(),
        )
        .unwrap();
        assert_eq!(known.size_from, SizeSource::KnownLength);
        assert!(
            !known
                .warnings
                .iter()
                .any(|w| matches!(w, EstimateWarning::ImplausibleLength { .. })),
            "a true length called implausible: {:?}",
            known.warnings
        );
        assert!(
            alone
                .warnings
                .iter()
                .any(|w| matches!(w, EstimateWarning::SizeFromPrior { .. }))
        );
        for (k, rig) in [scene.views.rig, known.rig, alone.rig]
            .into_iter()
            .enumerate()
        {
            let views = Views {
                rig,
                ..scene.views.clone()
            };
            let a = adapt_with(&fx.model, &views, &AdaptOptions::default()).unwrap();
            let (e, s) = similarity_error(&scene.truth_in_model, &index, &a.vertices, FACE);
            shape[k] += e * 10.0 / people as f64;
            size[k] += (s - 1.0).abs() / people as f64;
        }
    }
    eprintln!("shape mm {shape:?}, size error {size:?}");
    assert!(shape[0] < 1.2, "true cameras: {shape:?}");
    // The target is 10 % on the 100 people of docs/accuracy.md; 30 people
    // vary by a few percent more.
    for k in 1..3 {
        assert!(
            shape[k] <= 1.15 * shape[0],
            "within 10 % of the true cameras: {shape:?}"
        );
    }
    assert!(size[1] < 0.02, "with a known length: {size:?}");
    assert!(size[2] < 0.06, "from the prior alone: {size:?}");
}

#[test]
fn no_wrong_minimum_over_200_cases() {
    let Some(fx) = fixture() else { return };
    let mut rng = Rng::new(21);
    let mut guess_rng = Rng::new(22);
    let (mut worst_free, mut worst_guess) = (0.0f64, 0.0f64);
    let (mut false_alarms, mut unmarkable, mut beyond) = (0, 0, 0);
    for _ in 0..200 {
        let scene = phone_scene(&fx.data, &mut rng, &PhoneParams::default());
        let truth = true_focal(&scene);
        if !markable(&scene) {
            // Refused, naming the view; only from far round the side.
            let i = input(&scene, marks(&scene), None, false);
            let e = estimate_rig(&fx.model, &i, &EstimateOptions::default()).unwrap_err();
            assert!(
                matches!(
                    e,
                    EstimateError::TooFewPoints {
                        view: View::Profile,
                        ..
                    }
                ),
                "{e}"
            );
            assert!(scene.side_deg > 100.0, "{} degrees: {e}", scene.side_deg);
            unmarkable += 1;
            continue;
        }
        for guess in [false, true] {
            let i = input(
                &scene,
                marks(&scene),
                guess.then_some(&mut guess_rng),
                false,
            );
            let e = estimate_rig(&fx.model, &i, &EstimateOptions::default()).unwrap();
            false_alarms += e
                .warnings
                .iter()
                .filter(|w| matches!(w, EstimateWarning::FocalContradictsGuess { .. }))
                .count();
            for (c, t) in e.cameras.iter().zip(truth) {
                let err = (c.focal_px / t - 1.0).abs();
                // A wrong minimum is further off than its own uncertainty
                // says (the prototype's +190 %).
                let sd = c.focal_sd_px / c.focal_px;
                assert!(
                    (c.focal_px / t).ln().abs() < 4.0 * sd + 0.05,
                    "{err} with sd {sd}"
                );
                if guess {
                    worst_guess = worst_guess.max(err);
                    continue;
                }
                worst_free = worst_free.max(err);
                if err > 0.35 {
                    beyond += 1;
                }
            }
            assert!(
                (e.angle_deg - scene.side_deg).abs() < 15.0,
                "{} vs {}",
                e.angle_deg,
                scene.side_deg
            );
        }
    }
    eprintln!(
        "worst focal error: {worst_free:.3} without a guess, {worst_guess:.3} with one; {false_alarms} honest guesses called contradicted; {unmarkable} side photos too far round; {beyond} focal lengths beyond 35 % without a guess"
    );
    assert!(
        false_alarms <= 4,
        "{false_alarms} of 400 honest guesses called contradicted"
    );
    assert!(worst_guess < 0.10, "{worst_guess}");
    // Without a guess a focal length is known to 10-30 % (the perspective
    // of a face is a weak cue, weaker for a long lens and a side photo
    // that shows little); more than 35 % off is the exception.
    assert!(beyond <= 20, "{beyond} of 400 focal lengths beyond 35 %");
}

#[test]
fn a_warm_re_estimate_follows_a_drag() {
    let Some(fx) = fixture() else { return };
    let scene = phone_scene(&fx.data, &mut Rng::new(31), &PhoneParams::default());
    let options = EstimateOptions::default();
    let first = estimate_rig(
        &fx.model,
        &input(&scene, marks(&scene), None, false),
        &options,
    )
    .unwrap();
    let mut dragged = scene.views.front.clone();
    dragged.get_mut("nose_tip").unwrap().x += 4.0;
    let i = input(&scene, [&dragged, &scene.views.profile], None, false);
    let warm = reestimate(&fx.model, &i, &options, &first.state).unwrap();
    let cold = estimate_rig(&fx.model, &i, &options).unwrap();
    assert_eq!(warm.starts, 1);
    for v in 0..2 {
        let (w, c) = (warm.cameras[v].focal_px, cold.cameras[v].focal_px);
        assert!((w / c - 1.0).abs() < 0.01, "{w} vs {c}");
    }
    assert!((warm.angle_deg - cold.angle_deg).abs() < 0.5);
    // The drag undone: the first numbers come back.
    let back = reestimate(
        &fx.model,
        &input(&scene, marks(&scene), None, false),
        &options,
        &warm.state,
    )
    .unwrap();
    for v in 0..2 {
        let (b, f) = (&back.cameras[v], &first.cameras[v]);
        assert!(
            (b.focal_px / f.focal_px - 1.0).abs() < 0.005,
            "{} vs {}",
            b.focal_px,
            f.focal_px
        );
        assert!(
            (b.rms_px - f.rms_px).abs() < 0.2,
            "{} vs {}",
            b.rms_px,
            f.rms_px
        );
    }
}

fn error_of(
    scene: &PhoneScene,
    front: &BTreeMap<String, Point2<f64>>,
    profile: &BTreeMap<String, Point2<f64>>,
) -> EstimateError {
    let fx = fixture().unwrap();
    estimate_rig(
        &fx.model,
        &input(scene, [front, profile], None, false),
        &EstimateOptions::default(),
    )
    .unwrap_err()
}

#[test]
fn degenerate_input_is_refused_or_warned() {
    let Some(fx) = fixture() else { return };
    let scene = phone_scene(&fx.data, &mut Rng::new(41), &PhoneParams::default());
    // Two photos from the same side: the "profile" is a second frontal
    // photo, 10 degrees round.
    let near = phone_scene(
        &fx.data,
        &mut Rng::new(41),
        &PhoneParams {
            side_deg: (10.0, 10.0),
            ..Default::default()
        },
    );
    let e = estimate_rig(
        &fx.model,
        &input(&near, [&near.views.front, &near.views.front], None, false),
        &EstimateOptions::default(),
    );
    assert!(matches!(e, Err(EstimateError::SameSide { .. })), "{e:?}");
    // Too few marks in the profile.
    let few: BTreeMap<_, _> = scene
        .views
        .profile
        .iter()
        .take(5)
        .map(|(k, v)| (k.clone(), *v))
        .collect();
    let e = error_of(&scene, &scene.views.front, &few);
    assert!(
        matches!(
            e,
            EstimateError::TooFewPoints {
                view: View::Profile,
                marks: 5,
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("profile view"), "{e}");
    // Only the midline in the front: a line.
    let midline: BTreeMap<_, _> = scene
        .views
        .front
        .iter()
        .filter(|(k, _)| {
            [
                "head_top",
                "glabella",
                "nasion",
                "nose_tip",
                "subnasale",
                "lip_upper",
                "lip_lower",
                "chin",
            ]
            .contains(&k.as_str())
        })
        .map(|(k, v)| (k.clone(), Point2::new(1500.0 + 1e-3 * v.y, v.y)))
        .collect();
    let e = error_of(&scene, &midline, &scene.views.profile);
    assert!(
        matches!(e, EstimateError::Collinear { view: View::Front }),
        "{e}"
    );
    // A focal guess the marks contradict: two and a half times the truth.
    let mut i = input(&scene, marks(&scene), None, false);
    i.cameras[0].focal_px = Some(2.5 * true_focal(&scene)[0]);
    let e: RigEstimate = estimate_rig(&fx.model, &i, &EstimateOptions::default()).unwrap();
    assert!(
        e.warnings.iter().any(|w| matches!(
            w,
            EstimateWarning::FocalContradictsGuess {
                view: View::Front,
                ..
            }
        )),
        "{:?}",
        e.warnings
    );
    // A known length far off the head's kind (a unit mixed up: mm as cm).
    let mut i = input(&scene, marks(&scene), None, true);
    i.known_length.as_mut().unwrap().length *= 1.5;
    let e = estimate_rig(&fx.model, &i, &EstimateOptions::default()).unwrap();
    assert!(
        e.warnings
            .iter()
            .any(|w| matches!(w, EstimateWarning::ImplausibleLength { .. })),
        "{:?}",
        e.warnings
    );
    let honest = estimate_rig(
        &fx.model,
        &input(&scene, marks(&scene), None, true),
        &EstimateOptions::default(),
    )
    .unwrap();
    assert!(honest.warnings.is_empty(), "{:?}", honest.warnings);
    // An unknown feature in a known length.
    let mut i = input(&scene, marks(&scene), None, true);
    i.known_length.as_mut().unwrap().between[0] = "ear".into();
    let e = estimate_rig(&fx.model, &i, &EstimateOptions::default()).unwrap_err();
    assert!(
        matches!(e, EstimateError::KnownLength(_)) && e.to_string().contains("ear"),
        "{e}"
    );
}

#[test]
fn the_rig_is_in_the_views_units() {
    let Some(fx) = fixture() else { return };
    let scene = phone_scene(&fx.data, &mut Rng::new(51), &PhoneParams::default());
    let options = EstimateOptions::default();
    let cm = estimate_rig(
        &fx.model,
        &input(&scene, marks(&scene), None, false),
        &options,
    )
    .unwrap();
    let mut i = input(&scene, marks(&scene), None, false);
    i.rig_per_model = 10.0;
    let mm = estimate_rig(&fx.model, &i, &options).unwrap();
    let (a, b) = (
        cm.rig.profile.centre_in_rig(),
        mm.rig.profile.centre_in_rig(),
    );
    assert!(
        (b.coords - a.coords * 10.0).norm() < 1e-6 * b.coords.norm(),
        "{a} {b}"
    );
    assert!((mm.cameras[0].distance / cm.cameras[0].distance - 10.0).abs() < 1e-6);
    // The frontal camera is the rig frame.
    assert_eq!(
        cm.rig.front.camera_from_rig,
        nalgebra::Isometry3::identity()
    );
}

#[test]
fn one_photo_gives_a_head_with_its_depth_from_the_prior() {
    let Some(fx) = fixture() else { return };
    // People inside the modes' span, and with shape no mode holds (0.25 cm
    // bumps, as docs/accuracy.md's off-span people).
    for off_span_cm in [0.0, 0.25] {
        one_photo_against_two(fx, off_span_cm);
    }
}

fn one_photo_against_two(fx: &Fixture, off_span_cm: f64) {
    let mut rng = Rng::new(31);
    let mut guess_rng = Rng::new(32);
    let people = 12;
    let params = PhoneParams {
        off_span_cm,
        ..PhoneParams::default()
    };
    // Shape error (mm): both photos; the front photo alone.
    let (mut both, mut alone) = (0.0, 0.0);
    let mut done = 0;
    let empty = BTreeMap::new();
    while done < people {
        let scene = phone_scene(&fx.data, &mut rng, &params);
        if !markable(&scene) {
            continue;
        }
        done += 1;
        let index = SurfaceIndex::new(&scene.truth_in_model, &fx.data.neutral.triangles);
        let i = input(&scene, marks(&scene), Some(&mut guess_rng), false);
        let two = estimate_rig(&fx.model, &i, &EstimateOptions::default()).unwrap();
        let one_input = EstimateInput {
            marks: [&scene.views.front, &empty],
            ..i.clone()
        };
        let one = estimate_rig(&fx.model, &one_input, &EstimateOptions::default()).unwrap();
        assert_eq!(one.seen, [true, false]);
        assert!(
            one.warnings
                .iter()
                .any(|w| matches!(w, EstimateWarning::OneView { seen: View::Front })),
            "{:?}",
            one.warnings
        );
        // The front camera is measured: its focal length near the truth.
        let f = scene.views.rig.front.fx;
        assert!(
            (one.cameras[0].focal_px / f - 1.0).abs() < 0.15,
            "{} vs {f}",
            one.cameras[0].focal_px
        );
        let shape = |rig, profile: &BTreeMap<String, Point2<f64>>, head: Option<Vec<_>>| {
            let views = Views {
                rig,
                front: scene.views.front.clone(),
                profile: profile.clone(),
                landmarks: Default::default(),
                point_sd: Default::default(),
            };
            let options = AdaptOptions {
                one_photo_head: head,
                ..Default::default()
            };
            let a = adapt_with(&fx.model, &views, &options).unwrap();
            similarity_error(&scene.truth_in_model, &index, &a.vertices, FACE).0 * 10.0
        };
        both += shape(two.rig, &scene.views.profile, None) / people as f64;
        // Without the head there is nothing to take the depth from.
        let views = Views {
            rig: one.rig,
            front: scene.views.front.clone(),
            profile: empty.clone(),
            landmarks: Default::default(),
            point_sd: Default::default(),
        };
        assert!(adapt_with(&fx.model, &views, &AdaptOptions::default()).is_err());
        alone += shape(one.rig, &empty, Some(one.head.clone())) / people as f64;
    }
    eprintln!(
        "off-span {off_span_cm} cm: shape mm: both photos {both:.3}, the front photo alone {alone:.3}"
    );
    assert!(both < 2.0, "{both}");
    // A head whose depth is the prior's. On these 12 people the prior alone
    // does about as well as both photos on the face (1.16 / 1.30 mm inside
    // the modes, 1.43 / 1.36 mm with off-span bumps, 2026-12-14): the face
    // region is what the front photo sees; the depth is the prior's guess.
    assert!(alone < 2.0, "{alone}");
}

/// Every 20th vertex of the face, projected into the frontal photo with
/// `noise_px` of Gaussian noise: landmarks as a detector gives them.
fn landmarks(scene: &PhoneScene, rng: &mut Rng, noise_px: f64) -> Vec<VertexMark> {
    let front = &scene.views.rig.front;
    FACE.step_by(20)
        .filter_map(|v| {
            let px = front.project(&scene.truth_in_rig[v])?;
            let noise = nalgebra::Vector2::new(rng.normal(), rng.normal()) * noise_px;
            Some(VertexMark {
                vertex: v as u32,
                px: px + noise,
                sd_px: noise_px,
            })
        })
        .collect()
}

#[test]
fn frontal_landmarks_sharpen_the_head() {
    let Some(fx) = fixture() else { return };
    let mut rng = Rng::new(61);
    let people = 12;
    let mut shape = [0.0; 2];
    for _ in 0..people {
        let scene = phone_scene(&fx.data, &mut rng, &PhoneParams::default());
        let index = SurfaceIndex::new(&scene.truth_in_model, &fx.data.neutral.triangles);
        let dense = landmarks(&scene, &mut rng, 1.5);
        assert!(dense.len() > 400, "{} landmarks", dense.len());
        for (k, front_landmarks) in [&[][..], &dense[..]].into_iter().enumerate() {
            let i = EstimateInput {
                landmarks: [front_landmarks, &[]],
                ..input(&scene, marks(&scene), None, false)
            };
            let est = estimate_rig(&fx.model, &i, &EstimateOptions::default()).unwrap();
            // The report's reprojection error is the features' alone.
            assert_eq!(est.cameras[0].marks, scene.views.front.len());
            let views = Views {
                rig: est.rig,
                landmarks: [front_landmarks.to_vec(), Vec::new()],
                point_sd: Default::default(),
                ..scene.views.clone()
            };
            let a = adapt_with(&fx.model, &views, &AdaptOptions::default()).unwrap();
            let (e, _) = similarity_error(&scene.truth_in_model, &index, &a.vertices, FACE);
            shape[k] += e * 10.0 / people as f64;
        }
    }
    eprintln!(
        "shape mm: features {:.3}, with landmarks {:.3}",
        shape[0], shape[1]
    );
    assert!(shape[1] < 0.85 * shape[0], "{shape:?}");
}

#[test]
fn a_landmark_on_no_vertex_is_refused() {
    let Some(fx) = fixture() else { return };
    let scene = phone_scene(&fx.data, &mut Rng::new(71), &PhoneParams::default());
    let bad = [VertexMark {
        vertex: u32::MAX,
        px: Point2::new(10.0, 10.0),
        sd_px: 1.0,
    }];
    let i = EstimateInput {
        landmarks: [&bad, &[]],
        ..input(&scene, marks(&scene), None, false)
    };
    let e = estimate_rig(&fx.model, &i, &EstimateOptions::default()).unwrap_err();
    assert!(e.to_string().contains("landmark 0"), "{e}");
    let views = Views {
        landmarks: [bad.to_vec(), Vec::new()],
        point_sd: Default::default(),
        ..scene.views.clone()
    };
    let e = adapt_with(&fx.model, &views, &AdaptOptions::default()).unwrap_err();
    assert!(e.to_string().contains("landmark 0"), "{e}");
}

/// Per view, feature -> mark; and the found marks' deviations.
type Marks = [BTreeMap<String, Point2<f64>>; 2];
type Deviations = [BTreeMap<String, f64>; 2];

/// Found points: every mark moved by `sd_px` of noise, with that deviation.
fn found(scene: &PhoneScene, rng: &mut Rng, sd_px: f64) -> (Marks, Deviations) {
    let points = marks(scene).map(|m| {
        (m.iter())
            .map(|(n, p)| {
                let noise = nalgebra::Vector2::new(rng.normal(), rng.normal()) * sd_px;
                (n.clone(), p + noise)
            })
            .collect::<BTreeMap<_, _>>()
    });
    let sd = points
        .clone()
        .map(|m| m.into_keys().map(|n| (n, sd_px)).collect());
    (points, sd)
}

/// The head adapted to `points` with their deviations `sd`, on `rig`.
fn adapted(
    model: &Model,
    rig: face_core::camera::Rig,
    points: &Marks,
    sd: &Deviations,
) -> face_core::adapt::Adaptation {
    let views = Views {
        rig,
        front: points[0].clone(),
        profile: points[1].clone(),
        landmarks: Default::default(),
        point_sd: sd.clone(),
    };
    adapt_with(model, &views, &AdaptOptions::default()).unwrap()
}

#[test]
fn a_found_point_the_user_moves_is_followed_however_far() {
    let Some(fx) = fixture() else { return };
    let mut rng = Rng::new(81);
    let scene = phone_scene(&fx.data, &mut rng, &PhoneParams::default());
    let (mut points, mut sd) = found(&scene, &mut rng, 12.0);
    let chin = points[0]["chin"];
    // How far the head's chin is from its mark in the front photo, and a
    // typical point (the median), for the marks as they stand.
    let off_px = |points: &Marks, sd: &Deviations| {
        let i = EstimateInput {
            mark_sd_px: [&sd[0], &sd[1]],
            ..input(&scene, [&points[0], &points[1]], None, false)
        };
        let est = estimate_rig(&fx.model, &i, &EstimateOptions::default()).unwrap();
        let a = adapted(&fx.model, est.rig, points, sd);
        let name = |r: &&face_core::adapt::FeatureResidual| &fx.model.features[r.feature].name;
        let chin = a.residuals.iter().find(|r| name(r) == "chin").unwrap();
        let mut all: Vec<f64> = a.residuals.iter().filter_map(|r| r.px[0]).collect();
        all.sort_by(f64::total_cmp);
        (chin.px[0].unwrap(), all[all.len() / 2])
    };
    // Moved by the user: it has no deviation of its own, and the head comes
    // as near it as to a typical point (the parts leave each point of 12 px
    // noise a few pixels off).
    sd[0].remove("chin");
    for drop in [40.0, 80.0, 160.0] {
        points[0].insert("chin".into(), chin + nalgebra::Vector2::new(0.0, drop));
        let (off, typical) = off_px(&points, &sd);
        assert!(
            off < 1.5 * typical + 1.0,
            "moved {drop} px: the head's chin {off:.1} px away, a typical point {typical:.1}"
        );
    }
    // The same mark as a detector's: the robust losses discount it.
    sd[0].insert("chin".into(), 12.0);
    let (off, _) = off_px(&points, &sd);
    assert!(
        off > 50.0,
        "found 160 px off: the head followed to {off:.1} px"
    );
}

#[test]
fn a_found_point_left_behind_by_a_correction_is_said() {
    let Some(fx) = fixture() else { return };
    let mut rng = Rng::new(82);
    let scene = phone_scene(&fx.data, &mut rng, &PhoneParams::default());
    let (mut points, mut sd) = found(&scene, &mut rng, 1.0);
    let left_behind = |points: &Marks, sd: &Deviations| {
        let a = adapted(&fx.model, scene.views.rig, points, sd);
        (a.warnings.into_iter())
            .filter_map(|w| match w {
                Warning::FoundLeftBehind { feature, view, .. } => Some((feature, view)),
                _ => None,
            })
            .collect::<Vec<_>>()
    };
    assert_eq!(left_behind(&points, &sd), vec![]);
    // The chin moved 100 px down in the front photo: the head follows, and
    // leaves the profile's chin (found to a pixel) behind.
    let chin = points[0]["chin"] + nalgebra::Vector2::new(0.0, 100.0);
    points[0].insert("chin".into(), chin);
    sd[0].remove("chin");
    assert_eq!(
        left_behind(&points, &sd),
        vec![("chin".to_string(), View::Profile)]
    );
}

#[test]
fn a_profile_marked_on_its_midline_alone_says_the_turn_is_uncertain_and_an_ear_narrows_it() {
    let Some(fx) = fixture() else { return };
    let mut rng = Rng::new(31);
    let mut tried = 0;
    while tried < 5 {
        let scene = phone_scene(&fx.data, &mut rng, &PhoneParams::default());
        // The face's midline, as the profile's outline finds it.
        let midline: BTreeMap<String, Point2<f64>> = scene
            .views
            .profile
            .iter()
            .filter(|(n, _)| {
                let f = &fx.model.features[fx.model.feature_index(n.as_str()).unwrap()];
                f.side == face_core::model::Side::Mid && n.as_str() != "head_back"
            })
            .map(|(n, p)| (n.clone(), *p))
            .collect();
        if !markable(&scene) || midline.len() < 6 {
            continue;
        }
        tried += 1;
        let uncertain = |e: &face_core::calibrate::RigEstimate| {
            e.warnings
                .iter()
                .any(|w| matches!(w, EstimateWarning::UncertainTurn { .. }))
        };
        let options = EstimateOptions::default();
        let full = estimate_rig(
            &fx.model,
            &input(&scene, marks(&scene), None, true),
            &options,
        );
        let full = full.unwrap();
        let few = [&scene.views.front, &midline];
        // The midline and the ear (a vertex off it, as face_detect ties
        // the ear it finds): the point farthest out on the profile's side
        // at the eyes' height.
        let g = &fx.model.mesh.positions;
        let out = match PhoneParams::default().side {
            face_core::camera::ProfileSide::Right => -1.0,
            face_core::camera::ProfileSide::Left => 1.0,
        };
        let ear = (0..g.len())
            .filter(|&i| (0.0..5.0).contains(&g[i].y))
            .max_by(|&a, &b| (out * g[a].x).total_cmp(&(out * g[b].x)))
            .unwrap();
        let profile = scene.views.rig.profile;
        let ear = [VertexMark {
            vertex: ear as u32,
            px: profile.project(&scene.truth_in_rig[ear]).unwrap(),
            sd_px: 3.0,
        }];
        let with_ear = EstimateInput {
            landmarks: [&[], &ear],
            ..input(&scene, few, None, true)
        };
        let eared = estimate_rig(&fx.model, &with_ear, &options).unwrap();
        let rig = scene.views.rig;
        let truth = (rig.profile.camera_from_rig.rotation
            * rig.front.camera_from_rig.rotation.inverse())
        .angle()
        .to_degrees();
        let few = estimate_rig(&fx.model, &input(&scene, few, None, true), &options).unwrap();
        eprintln!(
            "turn sd: all marks {:.1} degrees, midline {:.1}, midline and ear {:.1} ({:.1} off)",
            full.angle_sd_deg,
            few.angle_sd_deg,
            eared.angle_sd_deg,
            eared.angle_deg - truth
        );
        assert!(!uncertain(&full), "{:?}", full.warnings);
        assert!(uncertain(&few), "{:?}", few.warnings);
        // The ear narrows the angle, and the truth lies within its
        // deviation; alone beside the midline it does not always pin it
        // (how far back the ear sits is the person's too): 2.9 to 11.3
        // degrees on these five.
        assert!(eared.angle_sd_deg < few.angle_sd_deg);
        assert!((eared.angle_deg - truth).abs() < eared.angle_sd_deg);
    }
}

#[test]
fn one_correction_does_not_make_a_true_lens_contradicted() {
    // The phone example's marks as if found (20 px each, about what
    // `face-cli detect` gives them), its photos' EXIF guesses right.
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/examples/phone-1");
    let file = read_views(&Path::new(dir).join("views.json")).unwrap();
    let model = shipped_head().unwrap();
    let guesses = focal_guesses(&file);
    let sd = file
        .points
        .clone()
        .map(|m| m.into_keys().map(|n| (n, 20.0)).collect());
    let estimate = |points: &Marks, sd: &Deviations, front_focal: f64| {
        let i = EstimateInput {
            marks: [&points[0], &points[1]],
            mark_sd_px: [&sd[0], &sd[1]],
            landmarks: [&[], &[]],
            cameras: std::array::from_fn(|v| CameraGuess {
                size_px: file.sizes[v].unwrap(),
                focal_px: Some(if v == 0 {
                    front_focal
                } else {
                    guesses[1].0.unwrap()
                }),
                locked: false,
            }),
            side: file.side,
            known_length: None,
            rig_per_model: 1.0,
        };
        estimate_rig(&model.model, &i, &EstimateOptions::default()).unwrap()
    };
    let contradicted = |e: &RigEstimate| {
        (e.warnings.iter())
            .filter(|w| matches!(w, EstimateWarning::FocalContradictsGuess { .. }))
            .count()
    };
    let exif = guesses[0].0.unwrap();
    let asis = estimate(&file.points, &sd, exif);
    assert_eq!(contradicted(&asis), 0, "{:?}", asis.warnings);
    // Each frontal point in turn moved down by the user (it has no deviation
    // of its own), 150 px (about a sixth of the eye span) and 600 px (a
    // point dragged across the face). Before the estimate weighed the
    // corrections like the other points, 5 of the 28 moved 150 px threw the
    // guess away, the front focal then up to three times the EXIF one; and
    // before the starts were refined with robust weights, the chin moved
    // 600 px still did, the front camera's distance 68 % off.
    let (mut said, mut worst) = (Vec::new(), [0.0_f64; 3]);
    for by in [150.0, 600.0] {
        for name in file.points[0].keys() {
            let (mut points, mut sd) = (file.points.clone(), sd.clone());
            points[0].get_mut(name).unwrap().y += by;
            sd[0].remove(name);
            let e = estimate(&points, &sd, exif);
            if contradicted(&e) > 0 {
                said.push(format!("{name} by {by}"));
            }
            let change = |a: f64, b: f64| (a / b - 1.0).abs();
            let (c, a) = (&e.cameras[0], &asis.cameras[0]);
            let now = [
                change(c.focal_px, a.focal_px),
                change(c.distance, a.distance),
                change(e.size, asis.size),
            ];
            worst = std::array::from_fn(|k| worst[k].max(now[k]));
        }
    }
    eprintln!(
        "corrections that threw a true lens away: {said:?}; worst change of the front focal, its distance and the size {worst:.3?}"
    );
    assert!(said.is_empty(), "{said:?}");
    assert!(
        worst[0] < 0.1 && worst[1] < 0.1 && worst[2] < 0.05,
        "{worst:?}"
    );
    // A cropped photo's guess, two and a half times its lens, is still told
    // with a correction among the marks (as without one; twice is not told
    // from marks of 20 px either way).
    let mut sd = sd.clone();
    sd[0].remove("glabella");
    let e = estimate(&file.points, &sd, 2.5 * exif);
    assert_eq!(contradicted(&e), 1, "{:?}", e.warnings);
}
