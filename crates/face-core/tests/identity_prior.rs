//! The identity prior on truth-known synthetic people from
//! `../shared/data/ict-facekit` (each test skips without that data): the
//! accuracy targets on people inside and outside the modes' span, and one
//! misplaced point.
// Test code: a failed unwrap is a failed test.
#![allow(clippy::unwrap_used, clippy::expect_used)]
use std::sync::OnceLock;

use face_core::adapt::{AdaptOptions, SUSPECT_WEIGHT, Stage, adapt_with};
use face_core::camera::View;
use face_core::io::ict::{IctData, locate};
use face_core::model::Model;
use face_core::surface::SurfaceIndex;
use face_core::synthetic::{
    DEFAULT_LAYOUT, Rng, SHIPPED_MODES, SceneParams, ict_model, ict_model_with_modes,
    mean_surface_distance, random_scene,
};

struct Fixture {
    data: IctData,
    plain: Model,
    prior: Model,
    spline_only: Model,
}

fn fixture() -> Option<&'static Fixture> {
    static FIXTURE: OnceLock<Option<Fixture>> = OnceLock::new();
    let f = FIXTURE.get_or_init(|| {
        let data = IctData::load(&locate()?).expect("the ICT data loads");
        let plain = ict_model(&data, DEFAULT_LAYOUT).expect("model");
        let prior = ict_model_with_modes(&data, DEFAULT_LAYOUT, SHIPPED_MODES).expect("model");
        let spline_only =
            Model::new(data.neutral.clone(), data.model_features(), vec![]).expect("model");
        Some(Fixture {
            data,
            plain,
            prior,
            spline_only,
        })
    });
    if f.is_none() {
        eprintln!("skipped: ../shared/data/ict-facekit not found (set FACEADAPT_ICT_DIR)");
    }
    f.as_ref()
}

const FACE: std::ops::Range<usize> = 0..9409;

/// Mean face-area error (mm) of: the prior stage, the full adaptation with
/// the prior, the old default (no prior), the spline warp alone.
fn errors(off_span_cm: f64, people: usize, seed: u64) -> Option<[f64; 4]> {
    let fx = fixture()?;
    let mut rng = Rng::new(seed);
    let params = SceneParams {
        off_span_cm,
        ..Default::default()
    };
    let prior_stage = AdaptOptions {
        stage: Stage::Prior,
        ..Default::default()
    };
    let mut sum = [0.0; 4];
    for _ in 0..people {
        let scene = random_scene(&fx.data, &mut rng, &params);
        let index = SurfaceIndex::new(&scene.truth_in_rig, &fx.data.neutral.triangles);
        let runs = [
            (&fx.prior, &prior_stage),
            (&fx.prior, &AdaptOptions::default()),
            (&fx.plain, &AdaptOptions::default()),
            (&fx.spline_only, &AdaptOptions::default()),
        ];
        for (s, (model, options)) in sum.iter_mut().zip(runs) {
            let a = adapt_with(model, &scene.views, options).expect("adapts");
            *s += mean_surface_distance(&index, &a.vertices, FACE) * 10.0 / people as f64;
        }
    }
    eprintln!(
        "off-span {off_span_cm} cm, {people} people: prior {:.3} mm, full {:.3} mm, old default {:.3} mm, spline warp {:.3} mm",
        sum[0], sum[1], sum[2], sum[3]
    );
    Some(sum)
}

fn check_targets([prior, full, old, spline]: [f64; 4], target: f64) {
    assert!(full <= target, "full {full:.3} mm, target {target} mm");
    assert!(full <= old - 0.3, "full {full:.3} vs old default {old:.3}");
    assert!(
        full <= spline - 0.2,
        "full {full:.3} vs spline warp {spline:.3}"
    );
    assert!(
        prior <= old - 0.2,
        "prior stage {prior:.3} vs old default {old:.3}"
    );
}

#[test]
fn people_inside_the_modes_span() {
    if let Some(e) = errors(0.0, 12, 7) {
        check_targets(e, 1.70);
    }
}

#[test]
fn people_with_shape_outside_the_span() {
    if let Some(e) = errors(0.25, 12, 17) {
        check_targets(e, 1.60);
    }
}

#[test]
fn one_misplaced_point_moves_the_face_only_near_it_and_is_flagged() {
    let Some(fx) = fixture() else { return };
    let mut rng = Rng::new(23);
    let params = SceneParams {
        noise_px: (0.5, 0.5),
        ..Default::default()
    };
    let mut worst: f64 = 0.0;
    for (k, name) in ["nose_tip", "mouth_r", "brow_r_mid", "chin"]
        .into_iter()
        .enumerate()
    {
        let scene = random_scene(&fx.data, &mut rng, &params);
        let good = adapt_with(&fx.prior, &scene.views, &AdaptOptions::default()).unwrap();
        // 2 cm off in the frontal photo (or the profile, every other case):
        // the pixels of 2 cm at the face's depth, across the image.
        let view = if k % 2 == 0 {
            View::Front
        } else {
            View::Profile
        };
        let f = fx.prior.feature_index(name).unwrap();
        let vertex = fx.prior.features[f].vertex as usize;
        let camera = scene.views.rig.camera(view);
        let at = scene.truth_in_rig[vertex];
        let px = camera.project(&at).unwrap();
        let beside = camera
            .project(&(at + nalgebra::Vector3::new(0.0, 2.0, 0.0)))
            .unwrap();
        let mut bad_views = scene.views.clone();
        let marks = match view {
            View::Front => &mut bad_views.front,
            View::Profile => &mut bad_views.profile,
        };
        marks.insert(name.into(), px + (beside - px));
        let bad = adapt_with(&fx.prior, &bad_views, &AdaptOptions::default()).unwrap();

        let r = bad.residuals.iter().find(|r| r.feature == f).unwrap();
        assert!(
            r.robust_weight.unwrap() < SUSPECT_WEIGHT,
            "{name}: weight {:?}",
            r.robust_weight
        );
        assert!(
            bad.warnings
                .iter()
                .any(|w| w.feature() == Some(name) && w.to_string().contains("misplaced")),
            "{name}: {:?}",
            bad.warnings
        );
        let far: Vec<usize> = FACE
            .filter(|&v| (good.vertices[v] - good.vertices[vertex]).norm() > 3.0)
            .collect();
        let moved = far
            .iter()
            .map(|&v| (bad.vertices[v] - good.vertices[v]).norm())
            .sum::<f64>()
            / far.len() as f64
            * 10.0;
        eprintln!("{name} 2 cm off in the {view} photo: the face beyond 3 cm moved {moved:.3} mm");
        worst = worst.max(moved);
    }
    assert!(worst < 0.5, "the face beyond 3 cm moved {worst:.3} mm");
}

#[test]
fn fewer_modes_than_the_model_has_can_be_asked_for() {
    let Some(fx) = fixture() else { return };
    let scene = random_scene(&fx.data, &mut Rng::new(31), &SceneParams::default());
    for max_modes in [0, 1, 10, 74] {
        let options = AdaptOptions {
            prior: face_core::prior::PriorOptions {
                max_modes,
                ..Default::default()
            },
            ..Default::default()
        };
        let a = adapt_with(&fx.prior, &scene.views, &options).unwrap();
        assert_eq!(a.prior.unwrap().weights.len(), max_modes);
    }
}
