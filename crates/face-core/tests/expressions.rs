//! Expressions carried onto truth-known synthetic people from
//! `../shared/data/ict-facekit` (skips without that data). A person's true
//! head with an expression is their identity plus the model's expression
//! offsets (ICT-FaceKit's own construction). Each person is adapted from
//! noisy marks, neutral, by the paper's rig or by two phone cameras (known),
//! and each of the 53 expressions is carried onto the adapted head.
// Test code: a failed unwrap is a failed test.
#![allow(clippy::unwrap_used, clippy::expect_used)]
use std::sync::OnceLock;

use face_core::adapt::{Adaptation, adapt};
use face_core::camera::ProfileSide;
use face_core::expressions::{Transfer, transfer};
use face_core::io::ict::{IctData, locate};
use face_core::model::Model;
use face_core::synthetic::{
    DEFAULT_LAYOUT, PhoneParams, Rng, SHIPPED_MODES, SceneParams, ict_model_with_modes,
    phone_scene, random_scene,
};
use nalgebra::{Matrix3, Point3, Vector3};

struct Fixture {
    data: IctData,
    model: Model,
}

fn fixture() -> Option<&'static Fixture> {
    static FIXTURE: OnceLock<Option<Fixture>> = OnceLock::new();
    let f = FIXTURE.get_or_init(|| {
        let data = IctData::load(&locate()?).expect("the ICT data loads");
        let model = ict_model_with_modes(&data, DEFAULT_LAYOUT, SHIPPED_MODES)
            .expect("model")
            .with_expressions(data.expressions().expect("expressions"))
            .expect("model");
        Some(Fixture { data, model })
    });
    if f.is_none() {
        eprintln!("skipped: ../shared/data/ict-facekit not found (set FACEADAPT_ICT_DIR)");
    }
    f.as_ref()
}

const FACE: std::ops::Range<usize> = 0..9409;
/// Where an expression moves the face by more than this (cm), its error is measured.
const MOVED_CM: f64 = 0.05;

/// A person adapted, neutral: their truth and pose, the adaptation.
struct Case {
    truth_in_rig: Vec<Point3<f64>>,
    true_rotation: Matrix3<f64>,
    adaptation: Adaptation,
}

fn cases(fx: &Fixture) -> Vec<(&'static str, Case)> {
    let mut rng = Rng::new(14);
    let mut out = Vec::new();
    for off_span_cm in [0.0, 0.3] {
        for _ in 0..2 {
            let params = SceneParams {
                off_span_cm,
                ..Default::default()
            };
            let s = random_scene(&fx.data, &mut rng, &params);
            let adaptation = adapt(&fx.model, &s.views).expect("adapts");
            out.push((
                "rig",
                Case {
                    truth_in_rig: s.truth_in_rig,
                    true_rotation: s.rig_from_model.linear,
                    adaptation,
                },
            ));
            let params = PhoneParams {
                off_span_cm,
                ..PhoneParams::whole_head([3024, 4032], ProfileSide::Right)
            };
            let s = phone_scene(&fx.data, &mut rng, &params);
            let adaptation = adapt(&fx.model, &s.views).expect("adapts");
            out.push((
                "phone",
                Case {
                    truth_in_rig: s.truth_in_rig,
                    true_rotation: s.rig_from_model.linear,
                    adaptation,
                },
            ));
        }
    }
    out
}

/// Per way of carrying (copied as they are, local map, gradients), the
/// mean over people and expressions of: the offset's error (mm), that
/// error relative to the offset's size, the expression mesh's error (mm),
/// all over the face where the expression moves it; and the time (ms).
#[derive(Default, Clone, Copy, Debug)]
struct Figures {
    offset_mm: f64,
    relative: f64,
    mesh_mm: f64,
    ms: f64,
}

#[test]
fn expressions_act_on_the_adapted_person_as_on_the_generic_head() {
    let Some(fx) = fixture() else { return };
    let expressions = fx.model.expressions().unwrap();
    let truth: Vec<Vec<Vector3<f64>>> = (0..expressions.len())
        .map(|k| fx.data.expression(k))
        .collect();
    let cases = cases(fx);
    let mut all = [Figures::default(); 3];
    let mut per_expression = vec![[0.0f64; 3]; expressions.len()];
    let mut neutral_mm = 0.0;
    for (kind, case) in &cases {
        let a = &case.adaptation;
        let in_model: Vec<Point3<f64>> = a.vertices.iter().map(|v| a.to_model_frame(v)).collect();
        let rotation = a.pose().rotation();
        let mut mine = [Figures::default(); 3];
        for (m, how) in [Transfer::Copy, Transfer::Local, Transfer::Gradient]
            .into_iter()
            .enumerate()
        {
            let start = std::time::Instant::now();
            let carried = transfer(&fx.model.mesh, expressions, &in_model, 1.0, how).offsets;
            mine[m].ms = start.elapsed().as_secs_f64() * 1e3;
            for (k, (d, e)) in carried.iter().zip(&truth).enumerate() {
                let (mut offset, mut size, mut mesh, mut moved) = (0.0, 0.0, 0.0, 0);
                for v in FACE.filter(|&v| e[v].norm() > MOVED_CM) {
                    let want = case.true_rotation * e[v];
                    let got = rotation * d[v];
                    offset += (got - want).norm();
                    size += want.norm();
                    mesh += (a.vertices[v] + got - (case.truth_in_rig[v] + want)).norm();
                    moved += 1;
                }
                if moved == 0 {
                    continue;
                }
                let n = (moved * expressions.len()) as f64;
                mine[m].offset_mm += 10.0 * offset / n;
                mine[m].mesh_mm += 10.0 * mesh / n;
                mine[m].relative += offset / size / expressions.len() as f64;
                per_expression[k][m] += 10.0 * offset / moved as f64 / cases.len() as f64;
            }
        }
        let neutral = FACE
            .map(|v| (a.vertices[v] - case.truth_in_rig[v]).norm())
            .sum::<f64>()
            / FACE.len() as f64;
        neutral_mm += 10.0 * neutral / cases.len() as f64;
        eprintln!(
            "{kind}: neutral face {:.2} mm; offset error copied {:.3} mm, local {:.3} mm ({:.1} %), gradient {:.3} mm ({:.1} %); gradient {:.0} ms",
            10.0 * neutral,
            mine[0].offset_mm,
            mine[1].offset_mm,
            100.0 * mine[1].relative,
            mine[2].offset_mm,
            100.0 * mine[2].relative,
            mine[2].ms
        );
        for (sum, m) in all.iter_mut().zip(mine) {
            let n = cases.len() as f64;
            sum.offset_mm += m.offset_mm / n;
            sum.relative += m.relative / n;
            sum.mesh_mm += m.mesh_mm / n;
            sum.ms += m.ms / n;
        }
    }
    for (name, f) in ["copied", "local map", "gradients"].iter().zip(&all) {
        eprintln!(
            "{name}: offset {:.3} mm ({:.1} % of the offset), expression mesh {:.2} mm, {:.0} ms",
            f.offset_mm,
            100.0 * f.relative,
            f.mesh_mm,
            f.ms
        );
    }
    eprintln!("neutral face {neutral_mm:.2} mm");
    for (k, name) in expressions.names().iter().enumerate() {
        let [c, l, g] = per_expression[k];
        eprintln!("  {name}: copied {c:.3}, local {l:.3}, gradient {g:.3} mm");
        assert!(
            c < g && g < l,
            "{name}: copied {c}, local {l}, gradient {g}"
        );
    }
    // The default (the copy) is the best; its error is the pose's.
    let [copy, local, gradient] = all;
    assert!(copy.relative < 0.03, "{copy:?}");
    assert!(copy.offset_mm < gradient.offset_mm, "{copy:?} {gradient:?}");
    assert!(
        gradient.offset_mm < local.offset_mm,
        "{gradient:?} {local:?}"
    );
    assert!(gradient.relative < 0.2, "{gradient:?}");
}
