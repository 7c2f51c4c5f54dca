//! The face in a photo and its 468 landmarks: the detector on the whole
//! photo (then, if it finds none, on overlapping tiles for a small face and
//! on the photo turned by quarter turns for one saved without its EXIF
//! orientation), the largest face's square enlarged 1.5 times and turned
//! upright by its eye line, the landmark network on that crop, and once more
//! on the square the landmarks themselves give, there on the crop and on
//! its mirror image at once, averaged (each landmark with its mirror
//! twin's: the measured table's `mirror`).
use nalgebra::{Point2, Point3, Vector2};

use crate::detector::{self, Detection};
use crate::features;
use crate::network::{self, NetworkError};
use crate::sampling::{Pyramid, Square, crop};

/// The landmark network's input side.
const LANDMARK_SIDE: usize = 192;
/// How much larger than the detected box the landmarks' square is.
const ENLARGE: f64 = 1.5;
/// Landmarks of the outer eye corners, on the image's left and right
/// (MediaPipe's canonical face mesh): they turn the second square upright.
pub const EYE_OUTER: [usize; 2] = [33, 263];
/// The landmark network's face presence below which its landmarks are not a
/// face's (MediaPipe's own threshold): 0.02 to 0.06 on a side view that the
/// detector took for a face, 1.00 on the frontal photos.
pub const MIN_PRESENCE: f64 = 0.5;
/// A face smaller than this (its box's side, photo pixels) is too small to
/// place feature points on.
pub const MIN_FACE_PX: f64 = 48.0;

/// A face found in a photo.
#[derive(Clone, Debug)]
pub struct Face {
    /// The detector's score, 0..1.
    pub score: f64,
    /// The landmark network's face presence, 0..1.
    pub presence: f64,
    /// The square the landmarks were found in (photo pixels).
    pub square: Square,
    /// The 468 landmarks: photo pixels, and a relative depth (photo pixels,
    /// smaller nearer the camera).
    pub landmarks: Vec<Point3<f64>>,
    /// Other faces the detector found (the largest one is taken).
    pub others: usize,
    /// The quarter turns (clockwise) by which the photo had to be turned for
    /// the face to be upright; 0 for an upright photo.
    pub quarter_turns: u8,
}

impl Face {
    /// A landmark in photo pixels.
    pub fn at(&self, k: usize) -> Point2<f64> {
        self.landmarks[k].xy()
    }

    /// The distance between the outer eye corners, photo pixels.
    pub fn eye_span(&self) -> f64 {
        (self.at(EYE_OUTER[1]) - self.at(EYE_OUTER[0])).norm()
    }

    /// The face's own axes in the photo: x from the image-left eye to the
    /// image-right eye, y a quarter turn clockwise from it (down the face).
    pub fn axes(&self) -> (Vector2<f64>, Vector2<f64>) {
        let x = (self.at(EYE_OUTER[1]) - self.at(EYE_OUTER[0])).normalize();
        (x, Vector2::new(-x.y, x.x))
    }
}

/// Why no face was found.
#[derive(Debug, thiserror::Error)]
pub enum FaceError {
    /// No face in the photo.
    #[error(
        "no face found (the photo was searched whole, in tiles and turned by quarter turns); \
         the face should be turned less than about 60 degrees from the camera, be lit, and fill at \
         least a tenth of the photo's shorter side"
    )]
    NoFace,
    /// The face is too small.
    #[error(
        "the face is only {px:.0} pixels across; feature points need at least {MIN_FACE_PX:.0} (a closer or larger photo)"
    )]
    TooSmall {
        /// The face's box side in pixels.
        px: f64,
    },
    /// A face was detected, but the landmark network does not see one in
    /// it: a side view, or a face turned too far.
    #[error(
        "the face found is not seen from the front (the landmark network's face presence is {presence:.2}, at least {MIN_PRESENCE} needed): the frontal photo must face the camera; if this is the side photo, the two photos are the wrong way round"
    )]
    NotFacing {
        /// The landmark network's face presence, 0..1.
        presence: f64,
    },
    /// The networks could not run.
    #[error(transparent)]
    Network(#[from] NetworkError),
}

/// The largest face in `pyramid`'s photo.
pub fn find_face(pyramid: &Pyramid) -> Result<Face, FaceError> {
    let size = pyramid.size();
    let whole = Square::letterbox(size);
    let mut tries: Vec<(Square, u8)> = vec![(whole, 0)];
    tries.extend(tiles(size).into_iter().map(|s| (s, 0)));
    for turns in 1..4u8 {
        tries.push((turned(whole, turns), turns));
    }
    let mut unfaced: Option<f64> = None;
    for (square, turns) in tries {
        let found = detect(pyramid, &square)?;
        let Some(largest) = found
            .iter()
            .max_by(|a, b| (a.1.size[0] * a.1.size[1]).total_cmp(&(b.1.size[0] * b.1.size[1])))
        else {
            continue;
        };
        let (mut square, mut detection) = largest.clone();
        // A face lying on its side (a photo without its EXIF orientation)
        // gives the detector's keypoints poorly: it is detected again in
        // the photo turned by the quarter turns its eye line says.
        let mut turns = turns;
        let eye_line = |s: &Square, d: &Detection| {
            s.to_photo(d.keypoints[1].x, d.keypoints[1].y, 1.0)
                - s.to_photo(d.keypoints[0].x, d.keypoints[0].y, 1.0)
        };
        let roll = {
            let e = eye_line(&square, &detection);
            e.y.atan2(e.x)
        };
        if roll.abs() > std::f64::consts::FRAC_PI_4 {
            let quarter =
                (-(roll / std::f64::consts::FRAC_PI_2).round() as i64).rem_euclid(4) as u8;
            let again = turned(square, (turns + quarter) % 4);
            if let Some(best) = detect(pyramid, &again)?
                .into_iter()
                .max_by(|a, b| (a.1.size[0] * a.1.size[1]).total_cmp(&(b.1.size[0] * b.1.size[1])))
            {
                (square, detection) = best;
                turns = (turns + quarter) % 4;
            }
        }
        let side = square.side * detection.size[0].max(detection.size[1]);
        if side < MIN_FACE_PX {
            // After a face the landmarks did not see, a tile's small one
            // is not the photo's face: that one's refusal stands.
            if unfaced.is_some() {
                continue;
            }
            return Err(FaceError::TooSmall { px: side });
        }
        let (second, points, presence) = follow(pyramid, &square, &detection)?;
        if presence < MIN_PRESENCE {
            // Not a face the landmarks follow: perhaps a turned try does.
            unfaced = Some(unfaced.map_or(presence, |p| p.max(presence)));
            continue;
        }
        return Ok(Face {
            score: detection.score,
            presence,
            square: second,
            landmarks: points,
            others: found.len() - 1,
            quarter_turns: turns,
        });
    }
    Err(
        unfaced.map_or(FaceError::NoFace, |presence| FaceError::NotFacing {
            presence,
        }),
    )
}

/// The landmarks of `detection` (found in `square`) and the face presence:
/// a rough run on its box enlarged and turned upright by its eye line, then
/// both ways on the square the rough landmarks give, which is returned.
fn follow(
    pyramid: &Pyramid,
    square: &Square,
    detection: &Detection,
) -> Result<(Square, Vec<Point3<f64>>, f64), NetworkError> {
    let photo = |p: Point2<f64>| square.to_photo(p.x, p.y, 1.0);
    let eyes = [photo(detection.keypoints[0]), photo(detection.keypoints[1])];
    let first = Square {
        centre: photo(detection.centre),
        side: square.side * detection.size[0].max(detection.size[1]) * ENLARGE,
        x_axis: (eyes[1] - eyes[0])
            .try_normalize(1e-12)
            .unwrap_or(square.x_axis),
    };
    let (rough, _) = landmarks(pyramid, &first, false)?;
    let second = square_of(&rough);
    let (points, presence) = both_ways(pyramid, &second, &features::mapping().mirror)?;
    Ok((second, points, presence))
}

/// A face seen from the front in a photo that should show a profile.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrontalFace {
    /// The landmark network's face presence, 0..1.
    pub presence: f64,
    /// How far the landmarks turn the face from the camera, degrees
    /// ([`turn_deg`]).
    pub turn_deg: f64,
}

/// A face in `pyramid`'s photo that is seen from the front, if there is
/// one: the detector's largest face in the whole photo, its eyes apart and
/// its nose between them as a frontal face's are (its eye keypoints at
/// least 0.3 of its box's width apart, the nose within 0.2 of it from their
/// middle: on the 144 rendered frontal photos at least 0.37 and within
/// 0.15), with the landmark network's presence and turn there. A profile
/// photo seldom gets so far, so its check costs a detector run.
pub fn frontal_face(pyramid: &Pyramid) -> Result<Option<FrontalFace>, NetworkError> {
    let whole = Square::letterbox(pyramid.size());
    let Some((square, d)) = detect(pyramid, &whole)?
        .into_iter()
        .max_by(|a, b| (a.1.size[0] * a.1.size[1]).total_cmp(&(b.1.size[0] * b.1.size[1])))
    else {
        return Ok(None);
    };
    // A face too small for points (a poster's on the wall) is not the
    // photo's.
    if square.side * d.size[0].max(d.size[1]) < MIN_FACE_PX {
        return Ok(None);
    }
    let [left, right, nose] = [d.keypoints[0], d.keypoints[1], d.keypoints[2]];
    let middle = nalgebra::center(&left, &right);
    if (right - left).norm() < 0.3 * d.size[0] || (nose.x - middle.x).abs() > 0.2 * d.size[0] {
        return Ok(None);
    }
    let (_, points, presence) = follow(pyramid, &square, &d)?;
    Ok(Some(FrontalFace {
        presence,
        turn_deg: turn_deg(&points, &features::mapping().mirror),
    }))
}

/// How far `landmarks` turn the face from the camera about its vertical,
/// degrees: each landmark and its mirror twin (`mirror`) lie across the
/// face, and a turn moves the one nearer the camera in depth by as much as
/// the sine of the turn, across by its cosine; summed over the pairs. NaN
/// where no pair lies across the face.
pub fn turn_deg(landmarks: &[Point3<f64>], mirror: &[usize]) -> f64 {
    if mirror.len() != landmarks.len() {
        return f64::NAN;
    }
    let [a, b] = EYE_OUTER.map(|k| landmarks[k].xy());
    let x = (b - a).try_normalize(1e-12).unwrap_or(Vector2::x());
    let (mut across, mut depth) = (0.0, 0.0);
    for (k, &twin) in mirror.iter().enumerate() {
        let d = landmarks[twin] - landmarks[k];
        let dx = d.xy().dot(&x);
        if dx > 0.0 {
            across += dx;
            depth += d.z;
        }
    }
    if across <= 0.0 {
        return f64::NAN;
    }
    depth.atan2(across).to_degrees().abs()
}

/// The faces the detector finds in `square`, with that square.
fn detect(pyramid: &Pyramid, square: &Square) -> Result<Vec<(Square, Detection)>, NetworkError> {
    let net = network::detector()?;
    let input = crop(pyramid, square, detector::SIDE, 1.0 / 127.5, -1.0);
    let out = net.run(input)?;
    Ok(detector::decode(&out[0], &out[1])
        .into_iter()
        .map(|d| (*square, d))
        .collect())
}

/// Overlapping squares of half the photo's longer side, for a face the whole
/// photo shows too small.
fn tiles(size: [u32; 2]) -> Vec<Square> {
    let [w, h] = size.map(f64::from);
    let side = w.max(h) / 2.0;
    let steps = |len: f64| -> Vec<f64> {
        let n = ((len - side) / (side / 2.0)).ceil().max(0.0) as usize;
        (0..=n)
            .map(|k| side / 2.0 + (len - side).max(0.0) * k as f64 / n.max(1) as f64)
            .collect()
    };
    let mut out = Vec::new();
    for y in steps(h) {
        for x in steps(w) {
            out.push(Square {
                centre: Point2::new(x, y),
                side,
                x_axis: Vector2::x(),
            });
        }
    }
    out
}

/// `square` seen turned by `turns` quarter turns clockwise.
fn turned(square: Square, turns: u8) -> Square {
    let x_axis = match turns % 4 {
        0 => Vector2::new(1.0, 0.0),
        1 => Vector2::new(0.0, -1.0),
        2 => Vector2::new(-1.0, 0.0),
        _ => Vector2::new(0.0, 1.0),
    };
    Square { x_axis, ..square }
}

/// The 468 landmarks found in `square`, in photo pixels, and the face
/// presence; `mirrored`: found on the crop's mirror image and put back in
/// the photo, so that index `k` is where the mirror twin of `k` is.
pub fn landmarks(
    pyramid: &Pyramid,
    square: &Square,
    mirrored: bool,
) -> Result<(Vec<Point3<f64>>, f64), NetworkError> {
    let net = network::landmarks()?;
    let side = LANDMARK_SIDE;
    let mut input = crop(pyramid, square, side, 1.0 / 255.0, 0.0);
    if mirrored {
        for row in input.chunks_exact_mut(3 * side) {
            for u in 0..side / 2 {
                for c in 0..3 {
                    row.swap(3 * u + c, 3 * (side - 1 - u) + c);
                }
            }
        }
    }
    let out = net.run(input)?;
    let n = side as f64;
    let points = out[0]
        .chunks_exact(3)
        .map(|c| {
            let u = f64::from(c[0]);
            let p = square.to_photo(if mirrored { n - u } else { u }, f64::from(c[1]), n);
            Point3::new(p.x, p.y, f64::from(c[2]) * square.side / n)
        })
        .collect();
    let presence = 1.0 / (1.0 + (-f64::from(out[1][0])).exp());
    Ok((points, presence))
}

/// The landmarks in `square` found on the crop and on its mirror image, each
/// averaged with its twin (`mirror[k]`, the landmark that the mirror image
/// puts where `k` is); the two run at once. With no such table (or one of
/// another length), the crop alone.
fn both_ways(
    pyramid: &Pyramid,
    square: &Square,
    mirror: &[usize],
) -> Result<(Vec<Point3<f64>>, f64), NetworkError> {
    let (direct, mirrored) = rayon::join(
        || landmarks(pyramid, square, false),
        || (!mirror.is_empty()).then(|| landmarks(pyramid, square, true)),
    );
    let (mut points, presence) = direct?;
    if let Some((mirrored, _)) = mirrored.transpose()?
        && mirror.len() == points.len()
    {
        for (p, &twin) in points.iter_mut().zip(mirror) {
            *p = Point3::from((p.coords + mirrored[twin].coords) / 2.0);
        }
    }
    Ok((points, presence))
}

/// The square the landmarks give: upright by the outer eye corners, about
/// their bounding box in that frame, enlarged like the detector's.
fn square_of(landmarks: &[Point3<f64>]) -> Square {
    let [a, b] = EYE_OUTER.map(|k| landmarks[k].xy());
    let x = (b - a).try_normalize(1e-12).unwrap_or(Vector2::x());
    let y = Vector2::new(-x.y, x.x);
    let (mut lo, mut hi) = ([f64::MAX; 2], [f64::MIN; 2]);
    for p in landmarks {
        let q = [p.xy().coords.dot(&x), p.xy().coords.dot(&y)];
        for k in 0..2 {
            lo[k] = lo[k].min(q[k]);
            hi[k] = hi[k].max(q[k]);
        }
    }
    let centre = x * (lo[0] + hi[0]) / 2.0 + y * (lo[1] + hi[1]) / 2.0;
    Square {
        centre: Point2::from(centre),
        side: (hi[0] - lo[0]).max(hi[1] - lo[1]) * ENLARGE,
        x_axis: x,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_turn_is_the_angle_of_the_twins_depth_across_the_face() {
        let mirror: Vec<usize> = (0..468)
            .map(|k| match k {
                33 => 263,
                263 => 33,
                k => k,
            })
            .collect();
        let turned = |deg: f64| {
            let (s, c) = deg.to_radians().sin_cos();
            let mut points = vec![Point3::origin(); 468];
            points[33] = Point3::new(100.0 - 30.0 * c, 50.0, -30.0 * s);
            points[263] = Point3::new(100.0 + 30.0 * c, 50.0, 30.0 * s);
            points
        };
        for deg in [0.0, 20.0, 50.0] {
            assert!((turn_deg(&turned(deg), &mirror) - deg).abs() < 1e-9);
        }
        // No pair across the face: no turn to tell.
        assert!(turn_deg(&turned(0.0), &(0..468).collect::<Vec<_>>()).is_nan());
        assert!(turn_deg(&turned(0.0), &mirror[..10]).is_nan());
    }
}
