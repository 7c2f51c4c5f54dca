//! Where the anchors lay a photo's points out, against the truth: phone-like
//! photos of truth-known synthetic people (`../shared/data/ict-facekit`;
//! skips without it), the anchors clicked at their true pixels, every other
//! point laid out by the generic head and compared with its true pixel.
#![allow(clippy::unwrap_used, clippy::expect_used)]
use face_app::initial_marks::{Photo, anchors, laid_out};
use face_core::calibrate::{
    CameraGuess, EstimateInput, EstimateOptions, EstimateWarning, NO_OWN_SD, estimate_rig,
};
use face_core::camera::View;
use face_core::io::ict::{IctData, locate};
use face_core::io::output::shipped_head;
use face_core::synthetic::{PhoneParams, Rng, phone_scene};
use nalgebra::Point2;

#[test]
fn anchors_lay_out_phone_photos_near_the_truth() {
    let Some(dir) = locate() else {
        eprintln!("skipped: ../shared/data/ict-facekit not found");
        return;
    };
    let data = IctData::load(&dir).unwrap();
    let head = shipped_head().unwrap();
    let model = &head.model;
    let params = PhoneParams::default();
    let mut rng = Rng::new(41);
    // Per view: the median and the 90th percentile of each photo's median
    // error, as a fraction of the face (nasion to chin).
    let mut medians: [Vec<f64>; 2] = Default::default();
    // The camera estimate on the laid-out points with the true lenses as
    // guesses (EXIF's): how often it calls a right guess contradicted.
    let (mut estimated, mut contradicted) = (0, 0);
    // Laid out but hidden in the photo, and shown but not laid out.
    let (mut extra, mut missing) = ([0; 2], [0; 2]);
    for _ in 0..40 {
        let scene = phone_scene(&data, &mut rng, &params);
        let mut layouts: [std::collections::BTreeMap<String, Point2<f64>>; 2] = Default::default();
        for (k, view) in [View::Front, View::Profile].into_iter().enumerate() {
            let camera = scene.views.rig.camera(view);
            let truth = |name: &str| {
                let f = &model.features[model.feature_index(name).unwrap()];
                camera
                    .project(&scene.truth_in_rig[f.vertex as usize])
                    .unwrap()
            };
            let to: Vec<(String, Point2<f64>)> = anchors(view, params.side)
                .iter()
                .map(|(n, _)| (n.to_string(), truth(n)))
                .collect();
            let photo = Photo {
                view,
                size: scene.size_px,
                focal_px: camera.fx,
                side: params.side,
            };
            let laid = laid_out(model, &model.mesh.positions, &photo, &to).unwrap();
            layouts[k] = laid.iter().cloned().collect();
            let seen = if k == 0 {
                &scene.views.front
            } else {
                &scene.views.profile
            };
            extra[k] += laid.iter().filter(|(n, _)| !seen.contains_key(n)).count();
            missing[k] += seen
                .keys()
                .filter(|n| !laid.iter().any(|(m, _)| m == *n))
                .count();
            let face = (truth("chin") - truth("nasion")).norm();
            let mut errors: Vec<f64> = laid
                .iter()
                .filter(|(n, _)| seen.contains_key(n) && !to.iter().any(|(a, _)| a == n))
                .map(|(n, p)| (p - truth(n)).norm() / face)
                .collect();
            if errors.len() < 5 {
                continue;
            }
            errors.sort_by(f64::total_cmp);
            medians[k].push(errors[errors.len() / 2]);
        }
        let input = EstimateInput {
            mark_sd_px: [NO_OWN_SD; 2],
            marks: [&layouts[0], &layouts[1]],
            landmarks: [&[], &[]],
            cameras: [scene.views.rig.front.fx, scene.views.rig.profile.fx].map(|f| CameraGuess {
                size_px: scene.size_px,
                focal_px: Some(f),
                locked: false,
            }),
            side: params.side,
            known_length: None,
            rig_per_model: 1.0,
        };
        if let Ok(e) = estimate_rig(model, &input, &EstimateOptions::default()) {
            estimated += 1;
            if e.warnings
                .iter()
                .any(|w| matches!(w, EstimateWarning::FocalContradictsGuess { .. }))
            {
                contradicted += 1;
            }
        }
    }
    eprintln!(
        "estimates on the laid-out points: {contradicted} of {estimated} call a true lens contradicted"
    );
    eprintln!(
        "laid out but hidden: {extra:?}, shown but not laid out: {missing:?} (front, profile; 40 photos)"
    );
    // 2026-12-14: [20, 67] and [17, 87]: about one of each per photo.
    for k in 0..2 {
        assert!(
            extra[k] <= 40 * 3 && missing[k] <= 40 * 3,
            "{extra:?} {missing:?}"
        );
    }
    assert!(
        estimated >= 30 && contradicted * 10 <= estimated,
        "{contradicted} of {estimated}"
    );
    for (k, view) in ["front", "profile"].iter().enumerate() {
        let m = &mut medians[k];
        m.sort_by(f64::total_cmp);
        let (median, p90) = (m[m.len() / 2], m[m.len() * 9 / 10]);
        eprintln!(
            "{view}: {} photos, median {median:.3}, 90th percentile {p90:.3} of nasion-chin",
            m.len()
        );
        // 2026-12-14: front 0.025 / 0.041, profile 0.049 / 0.090 (without
        // the yaw search the profile was 0.065 / 0.172).
        let (m_max, p_max) = if k == 0 { (0.04, 0.06) } else { (0.07, 0.12) };
        assert!(median < m_max, "{view}: {median}");
        assert!(p90 < p_max, "{view}: {p90}");
    }
}
