//! Where a new photo's points start: the generic head (or the head adapted
//! so far) projected into the photo, so the user only corrects them.
use face_core::adapt::Adaptation;
use face_core::camera::{ProfileSide, Rig, View};
use face_core::io::definition::LoadedModel;
use face_core::io::views::PairCamera;
use face_core::model::Model;
use face_core::synthetic::{front_sees, profile_sees, rig_from_model_axes};
use nalgebra::{Point2, Point3};

/// Whether a feature is normally visible in a view (the vocabulary's `seen_in`).
pub fn expected(model: &Model, feature: usize, view: View, side: ProfileSide) -> bool {
    let f = &model.features[feature];
    match view {
        View::Front => front_sees(f),
        View::Profile => profile_sees(f, side),
    }
}

/// Marks for the features expected in `view` of an image of `size`: the
/// adapted head's nodes projected by the cameras it was adapted on where
/// there is an adaptation, else the generic head facing the camera (of
/// the pair `pair`), fitted to the middle 40% of the image height.
pub fn initial_marks(
    head: &LoadedModel,
    pair: &PairCamera,
    view: View,
    size: [u32; 2],
    adapted: Option<(&Adaptation, &Rig)>,
) -> Vec<(String, Point2<f64>)> {
    let model = &head.model;
    let side = pair.side;
    let wanted = (0..model.features.len()).filter(|&i| expected(model, i, view, side));
    if let Some((a, rig)) = adapted {
        let camera = rig.camera(view);
        return wanted
            .filter_map(|i| {
                let f = &model.features[i];
                let p = camera.project(&a.vertices[f.vertex as usize])?;
                Some((f.name.clone(), p))
            })
            .collect();
    }
    let rig = pair.rig();
    let camera = rig.camera(view);
    // The generic head upright at (b, 0, b): a baseline in front of both cameras.
    let b = rig.front.centre_in_rig().x;
    let centre = Point3::new(b, 0.0, b);
    let scale = head.units.metres() / pair.units.metres();
    let axes = rig_from_model_axes();
    let projected: Vec<(String, Point2<f64>)> = wanted
        .filter_map(|i| {
            let f = &model.features[i];
            let v = model.mesh.positions[f.vertex as usize];
            let p = centre + axes * (v.coords * scale);
            Some((f.name.clone(), camera.project(&p)?))
        })
        .collect();
    fit(projected, size)
}

/// Scales and moves 2D points so their box is 40% of the image height,
/// centred across and a little above the middle.
fn fit(points: Vec<(String, Point2<f64>)>, [w, h]: [u32; 2]) -> Vec<(String, Point2<f64>)> {
    let (mut lo, mut hi) = (
        Point2::new(f64::MAX, f64::MAX),
        Point2::new(f64::MIN, f64::MIN),
    );
    for (_, p) in &points {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    let height = (hi.y - lo.y).max(hi.x - lo.x).max(1e-9);
    let s = 0.4 * h as f64 / height;
    let mid = nalgebra::center(&lo, &hi);
    let to = Point2::new(0.5 * w as f64, 0.45 * h as f64);
    points
        .into_iter()
        .map(|(n, p)| (n, to + (p - mid) * s))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use face_core::io::output::shipped_head;
    use face_core::io::views::Units;

    #[test]
    fn a_new_photo_gets_every_expected_feature_inside_the_image() {
        let head = shipped_head().unwrap();
        let m = &head.model;
        let pair = PairCamera {
            focal_px: 2400.0,
            baseline: 100.0,
            units: Units::Cm,
            side: ProfileSide::Right,
            principal_px: [[500.0, 700.0]; 2],
        };
        for view in [View::Front, View::Profile] {
            let marks = initial_marks(&head, &pair, view, [1000, 1400], None);
            let n = (0..m.features.len())
                .filter(|&i| expected(m, i, view, ProfileSide::Right))
                .count();
            assert_eq!(marks.len(), n, "{view}");
            for (name, p) in &marks {
                assert!(
                    p.x > 0.0 && p.x < 1000.0 && p.y > 0.0 && p.y < 1400.0,
                    "{view} {name} {p}"
                );
            }
            let get = |n: &str| marks.iter().find(|(k, _)| k == n).map(|(_, p)| *p).unwrap();
            assert!(get("chin").y > get("nose_tip").y, "{view}: upright");
            if view == View::Profile {
                // Seen from the subject's right, the face looks to the image's right.
                assert!(get("nose_tip").x > get("jaw_r_angle").x, "{view}");
            }
        }
    }
}
