//! Truth-known tests on synthetic people from `../shared/data/ict-facekit`.
//! Each test skips with a message when that data is absent.
// Test code: a failed unwrap is a failed test.
#![allow(clippy::unwrap_used, clippy::expect_used)]
use std::collections::BTreeMap;
use std::sync::OnceLock;

use face_core::adapt::{AdaptOptions, Fill, Placement, Stage, Views, adapt_with};
use face_core::border::Affine;
use face_core::camera::{ProfileSide, Rig};
use face_core::io::ict::{IctData, locate};
use face_core::layout::Layout;
use face_core::model::Model;
use face_core::parts::{PartOptions, RotationRule};
use face_core::rigid::euler_rotation;
use face_core::surface::SurfaceIndex;
use face_core::synthetic::{
    DEFAULT_LAYOUT, Rng, SceneParams, ict_model, mean_surface_distance, random_scene,
    rig_from_model_axes,
};
use face_core::triangulate::triangulate;
use nalgebra::{Point3, Vector3};

struct Fixture {
    data: IctData,
    local: Model,
    paper: Model,
}

fn fixture() -> Option<&'static Fixture> {
    static FIXTURE: OnceLock<Option<Fixture>> = OnceLock::new();
    let f = FIXTURE.get_or_init(|| {
        let dir = locate()?;
        let data = IctData::load(&dir).expect("the ICT data loads");
        let local = ict_model(&data, DEFAULT_LAYOUT).expect("local model");
        let paper = ict_model(&data, Layout::Paper).expect("paper model");
        Some(Fixture { data, local, paper })
    });
    if f.is_none() {
        eprintln!("skipped: ../shared/data/ict-facekit not found (set FACEADAPT_ICT_DIR)");
    }
    f.as_ref()
}

const FACE: std::ops::Range<usize> = 0..9409;
/// Head size (cm), for relative tolerances.
const HEAD_CM: f64 = 25.0;

/// Views in which both cameras see every feature of `model`, the feature on
/// vertex `v` being at `in_rig(v)`.
fn all_seen(model: &Model, rig: Rig, in_rig: impl Fn(usize) -> Point3<f64>) -> Views {
    let mut views = Views {
        rig,
        front: BTreeMap::new(),
        profile: BTreeMap::new(),
        landmarks: Default::default(),
        point_sd: Default::default(),
    };
    for f in &model.features {
        let p = in_rig(f.vertex as usize);
        views
            .front
            .insert(f.name.clone(), rig.front.project(&p).expect("in front"));
        views
            .profile
            .insert(f.name.clone(), rig.profile.project(&p).expect("in front"));
    }
    views
}

#[test]
fn noise_free_triangulation_is_exact() {
    let Some(fx) = fixture() else { return };
    let mut rng = Rng::new(3);
    for side in [ProfileSide::Right, ProfileSide::Left] {
        let params = SceneParams {
            noise_px: (0.0, 0.0),
            side,
            ..Default::default()
        };
        for _ in 0..5 {
            let scene = random_scene(&fx.data, &mut rng, &params);
            let mut count = 0;
            for f in &fx.local.features {
                let (Some(a), Some(b)) = (
                    scene.views.front.get(&f.name),
                    scene.views.profile.get(&f.name),
                ) else {
                    continue;
                };
                let t = triangulate(&scene.views.rig, *a, *b).expect("triangulates");
                let err = (t.point_in_rig - scene.truth_in_rig[f.vertex as usize]).norm();
                assert!(err < 1e-6 * HEAD_CM, "{}: {err} cm", f.name);
                count += 1;
            }
            assert_eq!(count, 20, "midline and one side are seen in both views");
        }
    }
}

#[test]
fn rigid_pose_of_a_transformed_generic_model_is_exact() {
    let Some(fx) = fixture() else { return };
    let model = &fx.local;
    let rig = Rig::orthogonal_pair(
        2600.0,
        110.0,
        [1000.0, 1500.0],
        [990.0, 1510.0],
        ProfileSide::Right,
    );
    let turn = euler_rotation(0.05, -0.12, 0.03);
    let (scale, offset) = (1.07, Vector3::new(111.0, 1.5, 108.0));
    let place =
        |p: &Point3<f64>| Point3::from(turn * rig_from_model_axes() * p.coords * scale + offset);
    let views = all_seen(model, rig, |v| place(&model.mesh.positions[v]));
    let options = AdaptOptions {
        stage: Stage::Rigid,
        ..Default::default()
    };
    let a = adapt_with(model, &views, &options).expect("adapts");
    let pose = a.rigid.pose;
    assert!((pose.rotation() - turn * rig_from_model_axes()).norm() < 1e-9);
    assert!((pose.scale - scale).abs() < 1e-9);
    assert!((pose.translation - offset).norm() < 1e-7);
    assert!(a.rigid.rms < 1e-7, "rms {}", a.rigid.rms);
    let worst = a
        .vertices
        .iter()
        .zip(&model.mesh.positions)
        .map(|(v, p)| (v - place(p)).norm())
        .fold(0.0, f64::max);
    assert!(worst < 1e-6, "every vertex lands: {worst} cm");
}

/// Applies a known map to each part's feature nodes, photographs the result
/// and checks that the adaptation finds the maps again.
fn recover_part_maps(
    rule: RotationRule,
    tolerance_cm: f64,
    map_of: impl Fn(usize, Point3<f64>) -> Affine,
) {
    let Some(fx) = fixture() else { return };
    let model = &fx.local;
    let rig = Rig::orthogonal_pair(
        2400.0,
        100.0,
        [1000.0, 1500.0],
        [1000.0, 1500.0],
        ProfileSide::Right,
    );
    let pose = Affine {
        linear: rig_from_model_axes(),
        offset: Vector3::new(100.0, 0.0, 100.0),
    };
    let mut target = model.mesh.positions.clone();
    let mut truth = Vec::new();
    for (k, part) in model.parts.iter().enumerate() {
        let map = map_of(k, model.part_centre(k));
        for &i in &part.features {
            let v = model.features[i].vertex as usize;
            target[v] = map.apply(&model.mesh.positions[v]);
        }
        truth.push(map);
    }
    // Photograph the moved feature nodes.
    let views = all_seen(model, rig, |v| pose.apply(&target[v]));
    let options = AdaptOptions {
        parts: PartOptions {
            rotation: rule,
            stretch_ridge: 0.0,
            ..Default::default()
        },
        ..Default::default()
    };
    let a = adapt_with(model, &views, &options).expect("adapts");
    for (k, part) in model.parts.iter().enumerate() {
        for &i in &part.features {
            let v = model.features[i].vertex as usize;
            let err = (a.vertices[v] - pose.apply(&target[v])).norm();
            assert!(
                err < tolerance_cm,
                "part {} node {}: {err} cm",
                part.name,
                model.features[i].name
            );
        }
        let face_core::adapt::PartOutcome::Fitted(fit) = &a.parts[k] else {
            panic!("part {} fitted", part.name)
        };
        assert!(fit.clamped.is_empty(), "{:?}", fit.clamped);
        let centre = model.part_centre(k);
        let moved_centre = pose.apply(&truth[k].apply(&centre));
        let fitted_centre = a.rigid.pose.apply(&fit.map.apply(&centre));
        assert!((moved_centre - fitted_centre).norm() < tolerance_cm);
    }
}

#[test]
fn known_part_rotations_are_recovered_at_the_feature_nodes() {
    recover_part_maps(RotationRule::LeastSquares, 1e-6 * HEAD_CM, |k, c| {
        let r = euler_rotation(0.02 * k as f64 - 0.08, 0.05 - 0.01 * k as f64, 0.03);
        let t = Vector3::new(0.1 * (k as f64 - 4.0), 0.05 * k as f64 - 0.2, 0.1);
        Affine {
            linear: r,
            offset: c.coords + t - r * c.coords,
        }
    });
}

// Per-axis stretches are recovered exactly by `parts::fit_part` (its unit
// test `exact_on_an_exactly_stretched_part`); through the whole pipeline the
// rigid stage first turns a stretched head by a hair, which a stretch in the
// model frame cannot express exactly, so that check lives at the part level.

struct Table {
    rigid: f64,
    full: f64,
    paper: f64,
    both_views_mm: f64,
    mirrored_mm: f64,
}

fn realistic(side: ProfileSide, people: usize, seed: u64) -> Option<Table> {
    let fx = fixture()?;
    let mut rng = Rng::new(seed);
    let params = SceneParams {
        side,
        ..Default::default()
    };
    let paper_options = AdaptOptions {
        fill: Fill::Harmonic,
        parts: PartOptions {
            rotation: RotationRule::LineGradient,
            ..Default::default()
        },
        ..Default::default()
    };
    let (mut rigid, mut full, mut paper) = (0.0, 0.0, 0.0);
    let (mut both, mut nb, mut mirrored, mut nm) = (0.0, 0, 0.0, 0);
    for _ in 0..people {
        let scene = random_scene(&fx.data, &mut rng, &params);
        let index = SurfaceIndex::new(&scene.truth_in_rig, &fx.data.neutral.triangles);
        let a = adapt_with(&fx.local, &scene.views, &AdaptOptions::default()).expect("adapts");
        rigid += mean_surface_distance(&index, &a.rigid_vertices, FACE) * 10.0;
        full += mean_surface_distance(&index, &a.vertices, FACE) * 10.0;
        let p = adapt_with(&fx.paper, &scene.views, &paper_options).expect("adapts");
        paper += mean_surface_distance(&index, &p.vertices, FACE) * 10.0;
        for pt in &a.points {
            let err = (pt.point_in_rig
                - scene.truth_in_rig[fx.local.features[pt.feature].vertex as usize])
                .norm()
                * 10.0;
            match pt.placement {
                Placement::BothViews { .. } => (both, nb) = (both + err, nb + 1),
                Placement::Mirrored { .. } => (mirrored, nm) = (mirrored + err, nm + 1),
                _ => {}
            }
        }
    }
    let n = people as f64;
    let t = Table {
        rigid: rigid / n,
        full: full / n,
        paper: paper / n,
        both_views_mm: both / nb as f64,
        mirrored_mm: mirrored / nm as f64,
    };
    eprintln!(
        "{side:?} profile, {people} people: rigid {:.3} mm, paper {:.3} mm, full {:.3} mm; points: both views {:.3} mm, mirrored {:.3} mm",
        t.rigid, t.paper, t.full, t.both_views_mm, t.mirrored_mm
    );
    Some(t)
}

#[test]
fn realistic_people_right_profile() {
    let Some(t) = realistic(ProfileSide::Right, 12, 7) else {
        return;
    };
    assert!(
        (2.4..3.8).contains(&t.rigid),
        "rigid stage {:.3} mm",
        t.rigid
    );
    assert!(
        t.full <= 2.3,
        "full adaptation {:.3} mm must be at most 2.3 mm",
        t.full
    );
    assert!(
        t.full < t.rigid - 0.5,
        "full {:.3} clearly beats rigid {:.3}",
        t.full,
        t.rigid
    );
    assert!(
        t.paper < t.rigid,
        "the paper's steps beat the rigid stage: {:.3} vs {:.3}",
        t.paper,
        t.rigid
    );
    assert!(
        t.full < t.paper,
        "the default beats the paper's layout: {:.3} vs {:.3}",
        t.full,
        t.paper
    );
    assert!(
        t.both_views_mm < 1.0,
        "two-view points {:.3} mm",
        t.both_views_mm
    );
    assert!(
        t.mirrored_mm < 1.6,
        "mirrored points {:.3} mm",
        t.mirrored_mm
    );
}

#[test]
fn realistic_people_left_profile() {
    let Some(t) = realistic(ProfileSide::Left, 8, 11) else {
        return;
    };
    assert!(t.full <= 2.4, "full adaptation {:.3} mm", t.full);
    assert!(
        t.full < t.rigid - 0.5,
        "full {:.3} clearly beats rigid {:.3}",
        t.full,
        t.rigid
    );
    assert!(
        t.mirrored_mm < 1.6,
        "mirrored points {:.3} mm",
        t.mirrored_mm
    );
}

#[test]
fn a_part_without_points_stays_rigid_and_says_so() {
    let Some(fx) = fixture() else { return };
    let mut rng = Rng::new(5);
    let mut scene = random_scene(&fx.data, &mut rng, &SceneParams::default());
    for name in ["mouth_r", "mouth_l", "lip_lower"] {
        scene.views.front.remove(name);
        scene.views.profile.remove(name);
    }
    let a = adapt_with(&fx.local, &scene.views, &AdaptOptions::default()).expect("adapts");
    let mouth = fx
        .local
        .parts
        .iter()
        .position(|p| p.name == "mouth")
        .expect("mouth part");
    assert!(matches!(
        a.parts[mouth],
        face_core::adapt::PartOutcome::Rigid { .. }
    ));
    assert!(
        a.warnings
            .iter()
            .any(|w| w.to_string().contains("'mouth' stays rigid")),
        "{:?}",
        a.warnings
    );
}
