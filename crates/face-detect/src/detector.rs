//! The short-range face detector's output decoded: its 896 SSD anchors,
//! the boxes and six keypoints regressed from them, and weighted non-max
//! suppression (MediaPipe's `face_detection_short_range` graph settings).
use nalgebra::Point2;

/// Input side of the detector.
pub const SIDE: usize = 128;
/// Scores under this (after the sigmoid) are not faces.
pub const MIN_SCORE: f64 = 0.5;
/// Boxes overlapping more than this (intersection over union) are one face.
const SAME_FACE_IOU: f64 = 0.3;

/// A face the detector found, in the input's unit square (0..1 both ways).
#[derive(Clone, Debug, PartialEq)]
pub struct Detection {
    /// The score, 0..1.
    pub score: f64,
    /// Box centre.
    pub centre: Point2<f64>,
    /// Box width and height.
    pub size: [f64; 2],
    /// Keypoints: the eye on the image's left, the eye on its right, nose
    /// tip, mouth centre, the ear tragion on the image's left, on its right.
    pub keypoints: [Point2<f64>; 6],
}

/// The anchors' centres (unit square): a 16 x 16 grid of stride 8 with two
/// anchors a cell, then an 8 x 8 grid of stride 16 with six (three layers
/// of that stride merged), all of unit size.
pub fn anchors() -> Vec<Point2<f64>> {
    let mut out = Vec::with_capacity(896);
    for (grid, per_cell) in [(16usize, 2usize), (8, 6)] {
        for y in 0..grid {
            for x in 0..grid {
                let c = Point2::new(
                    (x as f64 + 0.5) / grid as f64,
                    (y as f64 + 0.5) / grid as f64,
                );
                out.extend(std::iter::repeat_n(c, per_cell));
            }
        }
    }
    out
}

/// Decodes the detector's outputs (`regressors`: 896 x 16, `logits`: 896)
/// into faces, best first, overlapping boxes merged.
pub fn decode(regressors: &[f32], logits: &[f32]) -> Vec<Detection> {
    let side = SIDE as f64;
    let mut found: Vec<Detection> = anchors()
        .iter()
        .zip(regressors.chunks_exact(16))
        .zip(logits)
        .filter_map(|((anchor, r), &logit)| {
            let score = 1.0 / (1.0 + (-f64::from(logit).clamp(-100.0, 100.0)).exp());
            if score < MIN_SCORE {
                return None;
            }
            let at = |k: usize| {
                Point2::new(
                    anchor.x + f64::from(r[k]) / side,
                    anchor.y + f64::from(r[k + 1]) / side,
                )
            };
            Some(Detection {
                score,
                centre: at(0),
                size: [f64::from(r[2]) / side, f64::from(r[3]) / side],
                keypoints: std::array::from_fn(|k| at(4 + 2 * k)),
            })
        })
        .collect();
    found.sort_by(|a, b| b.score.total_cmp(&a.score));
    let mut faces = Vec::new();
    while let Some(best) = found.first().cloned() {
        let (same, rest): (Vec<_>, Vec<_>) = found
            .into_iter()
            .partition(|d| iou(&best, d) > SAME_FACE_IOU);
        faces.push(weighted(&best, &same));
        found = rest;
    }
    faces
}

/// The score-weighted mean of the boxes and keypoints of one face's
/// detections, with the best one's score.
fn weighted(best: &Detection, same: &[Detection]) -> Detection {
    let total: f64 = same.iter().map(|d| d.score).sum();
    let mean = |f: &dyn Fn(&Detection) -> Point2<f64>| {
        Point2::from(
            same.iter()
                .fold(nalgebra::Vector2::zeros(), |s, d| s + f(d).coords * d.score)
                / total,
        )
    };
    let size = mean(&|d| Point2::new(d.size[0], d.size[1]));
    Detection {
        score: best.score,
        centre: mean(&|d| d.centre),
        size: [size.x, size.y],
        keypoints: std::array::from_fn(|k| mean(&|d| d.keypoints[k])),
    }
}

fn iou(a: &Detection, b: &Detection) -> f64 {
    let overlap = |k: usize| {
        let (ca, cb) = (a.centre[k], b.centre[k]);
        let (ha, hb) = (a.size[k] / 2.0, b.size[k] / 2.0);
        ((ca + ha).min(cb + hb) - (ca - ha).max(cb - hb)).max(0.0)
    };
    let inter = overlap(0) * overlap(1);
    let union = a.size[0] * a.size[1] + b.size[0] * b.size[1] - inter;
    if union > 0.0 { inter / union } else { 0.0 }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn there_are_896_anchors_inside_the_square() {
        let a = anchors();
        assert_eq!(a.len(), 896);
        assert!(
            a.iter()
                .all(|p| p.x > 0.0 && p.x < 1.0 && p.y > 0.0 && p.y < 1.0)
        );
        assert_eq!(a[0], Point2::new(1.0 / 32.0, 1.0 / 32.0));
        assert_eq!(a[512], Point2::new(1.0 / 16.0, 1.0 / 16.0));
    }

    #[test]
    fn overlapping_boxes_are_one_face_and_apart_ones_two() {
        let mut regressors = vec![0f32; 896 * 16];
        let mut logits = vec![-10f32; 896];
        // Anchors 0 and 1 share a centre; anchor 300 is far away.
        for (i, dx) in [(0usize, 0.0f32), (1, 2.0), (300, 0.0)] {
            regressors[i * 16] = dx;
            regressors[i * 16 + 2] = 20.0;
            regressors[i * 16 + 3] = 20.0;
            logits[i] = 3.0;
        }
        let faces = decode(&regressors, &logits);
        assert_eq!(faces.len(), 2);
        let x = faces.iter().map(|f| f.centre.x).fold(f64::MAX, f64::min);
        assert!(
            (x - (1.0 / 32.0 + 1.0 / 128.0)).abs() < 1e-9,
            "merged centre {x}"
        );
    }
}
