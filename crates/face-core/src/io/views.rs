//! The views file, format `face-views/1` (JSON): the camera and the marks
//! of both photos. See `docs/formats.md`.
use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

use nalgebra::{Matrix3, Point2, Point3, Rotation3, Translation3, UnitQuaternion};
use serde::Deserialize;
use serde::de::{self, MapAccess, Visitor};

use super::read::{TEXT_LIMIT, read_text};
use super::{IoError, key, quoted};
use crate::adapt::{VertexMark, Views};
use crate::calibrate::{KnownLength, NO_OWN_SD};
use crate::camera::{Camera, ProfileSide, Rig};
use crate::model::Model;

/// A length unit of the rig (and of OBJ output).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Units {
    /// Millimetres.
    Mm,
    /// Centimetres (the default, as in the paper).
    #[default]
    Cm,
    /// Metres.
    M,
}

impl Units {
    /// Metres per unit.
    pub fn metres(self) -> f64 {
        match self {
            Units::Mm => 0.001,
            Units::Cm => 0.01,
            Units::M => 1.0,
        }
    }
    /// The unit's symbol.
    pub fn name(self) -> &'static str {
        match self {
            Units::Mm => "mm",
            Units::Cm => "cm",
            Units::M => "m",
        }
    }
    /// Parses `mm`, `cm` or `m`.
    pub fn parse(s: &str) -> Option<Units> {
        match s {
            "mm" => Some(Units::Mm),
            "cm" => Some(Units::Cm),
            "m" => Some(Units::M),
            _ => None,
        }
    }
}

/// A parsed and validated views file.
#[derive(Clone, Debug)]
pub struct ViewsFile {
    /// The cameras as the file describes them.
    pub camera: CameraSpec,
    /// Feature name -> pixel, frontal and profile photo.
    pub points: [BTreeMap<String, Point2<f64>>; 2],
    /// Feature name -> the point's own standard deviation, pixels, where the
    /// file gives one (`[x, y, sd_px]`: what `face-cli detect` writes for a
    /// found point, from its measured error).
    pub point_sd: [BTreeMap<String, f64>; 2],
    /// Unit of the baseline, the 3D points and OBJ output.
    pub units: Units,
    /// Which side the profile shows.
    pub side: ProfileSide,
    /// The photos, resolved against the file's directory, if named.
    pub images: [Option<PathBuf>; 2],
    /// Image sizes in pixels, if given (required for `estimate`).
    pub sizes: [Option<[u32; 2]>; 2],
    /// The `.pts` files the marks were read from, resolved like the photos.
    pub pts: [Option<PathBuf>; 2],
    /// Per view (front, profile), the landmarks tied to the shipped head's
    /// vertices (`front.landmarks`, `profile.landmarks`: what `face-cli
    /// detect` finds beside the points).
    pub landmarks: [Vec<VertexMark>; 2],
}

/// How a views file describes its cameras.
#[derive(Clone, Debug, PartialEq)]
pub enum CameraSpec {
    /// `orthogonal-pair`: the paper's rig, eq. (1).
    Pair(PairCamera),
    /// `calibrated-pair`: two pinhole cameras given in full.
    Calibrated(Rig),
    /// `estimate`: both cameras estimated from the marks
    /// ([`crate::calibrate`]).
    Estimate(EstimateSpec),
}

/// The `estimate` camera of a views file: what is known of the cameras.
#[derive(Clone, Debug, PartialEq)]
pub struct EstimateSpec {
    /// Focal length guesses in pixels (frontal, profile), where given.
    pub focal_px: [Option<f64>; 2],
    /// Per view, whether the focal length is held at `focal_px` (an
    /// extension of the issue's format: `"locked": true` beside it).
    pub locked: [bool; 2],
    /// A known length on the face, in the file's units.
    pub known_length: Option<KnownLength>,
}

impl ViewsFile {
    /// The cameras, where the file gives them (`None` for `estimate`).
    pub fn rig(&self) -> Option<Rig> {
        match &self.camera {
            CameraSpec::Pair(p) => Some(p.rig()),
            CameraSpec::Calibrated(rig) => Some(*rig),
            CameraSpec::Estimate(_) => None,
        }
    }

    /// The marks with the cameras `rig`.
    pub fn views_with(&self, rig: Rig) -> Views {
        let [front, profile] = self.points.clone();
        Views {
            rig,
            front,
            profile,
            landmarks: self.landmarks.clone(),
            point_sd: self.point_sd.clone(),
        }
    }

    /// Drops the marks of features that `model` lacks (a face-only mesh
    /// has no `head_top`), saying which in the returned warnings; a name
    /// that is no feature of the vocabulary is a typo, an error naming the
    /// nearest one. `path` names the file in both.
    pub fn keep_features_of(&mut self, model: &Model, path: &Path) -> Result<Vec<String>, IoError> {
        let mut warnings = Vec::new();
        for ((points, sd), view) in (self.points.iter_mut())
            .zip(&mut self.point_sd)
            .zip(["front", "profile"])
        {
            for name in points.keys() {
                if model.feature_index(name).is_some() || super::vocabulary::entry(name).is_some() {
                    continue;
                }
                let hint = match super::vocabulary::nearest(name) {
                    Some(n) => format!("; did you mean '{n}'?"),
                    None => String::new(),
                };
                return Err(IoError::parse(
                    path,
                    0,
                    format!(
                        "{view}.points.{}: not a feature of the vocabulary (assets/vocabulary.toml){hint}",
                        key(name)
                    ),
                ));
            }
            points.retain(|name, _| {
                let known = model.feature_index(name).is_some();
                if !known {
                    warnings.push(format!(
                        "{}: {view}.points.{name}: the model has no such feature; the mark is ignored",
                        path.display()
                    ));
                }
                known
            });
            sd.retain(|name, _| points.contains_key(name));
        }
        let vertices = model.mesh.positions.len();
        if (self.landmarks.iter().flatten()).any(|l| l.vertex as usize >= vertices) {
            warnings.push(
                self.drop_landmarks(path, &format!("the model has only {vertices} vertices")),
            );
        }
        Ok(warnings)
    }

    /// Drops the landmarks (tied to the shipped head's vertices, they mean
    /// nothing on another model), returning the warning that says so and
    /// `why`.
    pub fn drop_landmarks(&mut self, path: &Path, why: &str) -> String {
        let [front, profile] = std::mem::take(&mut self.landmarks).map(|l| l.len());
        let fields = match (front, profile) {
            (_, 0) => "front.landmarks",
            (0, _) => "profile.landmarks",
            _ => "front.landmarks and profile.landmarks",
        };
        format!(
            "{}: {fields}: {} landmarks are tied to the shipped head's vertices and {why}; they are ignored",
            path.display(),
            front + profile
        )
    }

    /// Drops the landmarks near the frontal points that have no deviation
    /// of their own (placed or moved by the user, not found), as
    /// [`crate::adapt::landmarks_beside`] does, where some point has one (a
    /// file whose points have none tells nothing of which are the user's);
    /// says how many, and near which points, where any.
    pub fn drop_landmarks_near_own(&mut self, model: &Model, path: &Path) -> Option<String> {
        let own = crate::adapt::users_own(self.points[0].keys(), &self.point_sd[0]);
        let front = &self.landmarks[0];
        let kept = crate::adapt::landmarks_beside(model, front, own.iter().copied());
        let dropped = front.len() - kept.len();
        if dropped == 0 {
            return None;
        }
        let near: Vec<&str> = (own.iter().copied())
            .filter(|&n| crate::adapt::landmarks_beside(model, front, [n]).len() < front.len())
            .collect();
        self.landmarks[0] = kept;
        Some(format!(
            "{}: front.landmarks: the {dropped} near your own points ({}) are not fitted: a point you placed outweighs the detector there",
            path.display(),
            near.join(", ")
        ))
    }

    /// The marks with the file's own cameras (`None` for `estimate`).
    pub fn views(&self) -> Option<Views> {
        self.rig().map(|rig| self.views_with(rig))
    }

    /// The `orthogonal-pair` camera, if the file has one.
    pub fn pair(&self) -> Option<PairCamera> {
        match &self.camera {
            CameraSpec::Pair(p) => Some(*p),
            _ => None,
        }
    }
}

/// The camera of an `orthogonal-pair` views file: eq. (1)'s focal length,
/// baseline and principal points.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairCamera {
    /// `f` in pixels.
    pub focal_px: f64,
    /// `b`, in `units`.
    pub baseline: f64,
    /// Unit of the baseline and of everything measured.
    pub units: Units,
    /// Which side the profile shows.
    pub side: ProfileSide,
    /// `(X_F0, Y_F0)` and `(X_P0, Y_P0)`.
    pub principal_px: [[f64; 2]; 2],
}

impl PairCamera {
    /// The rig of eq. (1).
    pub fn rig(&self) -> Rig {
        Rig::orthogonal_pair(
            self.focal_px,
            self.baseline,
            self.principal_px[0],
            self.principal_px[1],
            self.side,
        )
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Raw {
    format: String,
    camera: RawCamera,
    front: RawView,
    profile: RawView,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCamera {
    model: String,
    focal_px: Option<f64>,
    baseline: Option<f64>,
    front_principal_px: Option<[f64; 2]>,
    profile_principal_px: Option<[f64; 2]>,
    units: Option<String>,
    front: Option<serde_json::Value>,
    profile: Option<serde_json::Value>,
    known_length: Option<RawKnownLength>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGuess {
    focal_px: Option<f64>,
    locked: Option<bool>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawKnownLength {
    between: [String; 2],
    length: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPinhole {
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    /// Rows: the camera's right, down and forward axes in the rig frame.
    rotation: [[f64; 3]; 3],
    /// Projection centre in the rig frame.
    centre: [f64; 3],
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawView {
    image: Option<String>,
    size_px: Option<[u32; 2]>,
    side: Option<String>,
    /// An iBUG-68 `.pts` file (frontal view), relative to the views file.
    pts: Option<String>,
    /// `[vertex, x, y, sd_px]` per landmark (frontal view), checked in
    /// [`landmarks_of`] so that errors name the entry.
    landmarks: Option<serde_json::Value>,
    #[serde(default)]
    points: Points,
}

/// Feature name -> pixel and its optional standard deviation, refusing a
/// name given twice (JSON parsers usually let the last one win silently).
#[derive(Default)]
struct Points(BTreeMap<String, ([f64; 2], Option<f64>)>);

impl<'de> Deserialize<'de> for Points {
    fn deserialize<D: de::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Points;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("an object of feature name -> [x, y] or [x, y, sd_px] in pixels")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Points, A::Error> {
                let mut out = BTreeMap::new();
                while let Some(name) = map.next_key::<String>()? {
                    let value: Vec<f64> = map
                        .next_value()
                        .map_err(|e| de::Error::custom(format!("point {}: {e}", quoted(&name))))?;
                    let value = match value[..] {
                        [x, y] => ([x, y], None),
                        [x, y, sd] if sd.is_finite() && sd > 0.0 => ([x, y], Some(sd)),
                        [_, _, sd] => {
                            return Err(de::Error::custom(format!(
                                "point {}: sd_px must be a positive number of pixels, got {sd}",
                                quoted(&name)
                            )));
                        }
                        _ => {
                            return Err(de::Error::custom(format!(
                                "point {}: expected [x, y] or [x, y, sd_px] in pixels, got {} numbers",
                                quoted(&name),
                                value.len()
                            )));
                        }
                    };
                    if out.insert(name.clone(), value).is_some() {
                        return Err(de::Error::custom(format!(
                            "feature {} is given twice",
                            quoted(&name)
                        )));
                    }
                }
                Ok(Points(out))
            }
        }
        d.deserialize_map(V)
    }
}

/// Reads and validates a views file.
pub fn read_views(path: &Path) -> Result<ViewsFile, IoError> {
    parse_views(&read_text(path, TEXT_LIMIT)?, path)
}

/// Parses views text; `path` names the file in errors and anchors image paths.
pub fn parse_views(text: &str, path: &Path) -> Result<ViewsFile, IoError> {
    let raw: Raw =
        serde_json::from_str(text).map_err(|e| IoError::parse(path, e.line(), e.to_string()))?;
    let bad = |field: &str, msg: String| IoError::parse(path, 0, format!("{field}: {msg}"));
    if raw.format != "face-views/1" {
        return Err(bad(
            "format",
            format!("expected \"face-views/1\", got \"{}\"", raw.format),
        ));
    }
    let units = match raw.camera.units.as_deref() {
        None => Units::Cm,
        Some(u) => Units::parse(u).ok_or_else(|| {
            bad(
                "camera.units",
                format!("expected \"mm\", \"cm\" or \"m\", got \"{u}\""),
            )
        })?,
    };
    let side = match raw.profile.side.as_deref() {
        None | Some("right") => ProfileSide::Right,
        Some("left") => ProfileSide::Left,
        Some(s) => {
            return Err(bad(
                "profile.side",
                format!("expected \"right\" or \"left\", got \"{s}\""),
            ));
        }
    };
    let positive = |field: &str, v: Option<f64>| -> Result<f64, IoError> {
        match v {
            None => Err(bad(field, "missing".into())),
            Some(v) if v.is_finite() && v > 0.0 => Ok(v),
            Some(v) => Err(bad(field, format!("must be a positive number, got {v}"))),
        }
    };
    // Lengths and focal lengths a camera can have: the rest would only
    // show later, blamed on a mark.
    let within = |field: &str, v: Option<f64>, (lo, hi): (f64, f64)| -> Result<f64, IoError> {
        let v = positive(field, v)?;
        if (lo..=hi).contains(&v) {
            Ok(v)
        } else {
            Err(bad(
                field,
                format!("{v:e} is not between {lo:e} and {hi:e}"),
            ))
        }
    };
    let pair = |field: &str, v: Option<[f64; 2]>| -> Result<[f64; 2], IoError> {
        let v = v.ok_or_else(|| bad(field, "missing".into()))?;
        if v.iter().all(|c| c.is_finite()) {
            Ok(v)
        } else {
            Err(bad(field, "must be two finite numbers".into()))
        }
    };
    let c = &raw.camera;
    // A key of another camera model would be ignored: an error instead.
    let given = [
        ("focal_px", c.focal_px.is_some()),
        ("baseline", c.baseline.is_some()),
        ("front_principal_px", c.front_principal_px.is_some()),
        ("profile_principal_px", c.profile_principal_px.is_some()),
        ("front", c.front.is_some()),
        ("profile", c.profile.is_some()),
        ("known_length", c.known_length.is_some()),
    ];
    let allowed: &[&str] = match c.model.as_str() {
        "orthogonal-pair" => &[
            "focal_px",
            "baseline",
            "front_principal_px",
            "profile_principal_px",
        ],
        "calibrated-pair" => &["front", "profile"],
        _ => &["front", "profile", "known_length"],
    };
    if let Some((key, _)) = given.iter().find(|(k, g)| *g && !allowed.contains(k)) {
        let hint = match (c.model.as_str(), *key) {
            ("estimate", "focal_px") => {
                " (a focal length guess goes in camera.front.focal_px or camera.profile.focal_px)"
            }
            _ => "",
        };
        return Err(bad(
            &format!("camera.{key}"),
            format!("is not a key of the {} camera{hint}", quoted(&c.model)),
        ));
    }
    let camera = match c.model.as_str() {
        "orthogonal-pair" => {
            let camera = PairCamera {
                focal_px: within("camera.focal_px", c.focal_px, FOCAL_PX)?,
                baseline: within("camera.baseline", c.baseline, LENGTH)?,
                units,
                side,
                principal_px: [
                    pair("camera.front_principal_px", c.front_principal_px)?,
                    pair("camera.profile_principal_px", c.profile_principal_px)?,
                ],
            };
            CameraSpec::Pair(camera)
        }
        "calibrated-pair" => {
            let cam = |field: &str, p: &Option<serde_json::Value>| -> Result<Camera, IoError> {
                let p = p.as_ref().ok_or_else(|| bad(field, "missing".into()))?;
                let p = RawPinhole::deserialize(p).map_err(|e| bad(field, e.to_string()))?;
                pinhole(&p).map_err(|m| bad(field, m))
            };
            CameraSpec::Calibrated(Rig {
                front: cam("camera.front", &c.front)?,
                profile: cam("camera.profile", &c.profile)?,
            })
        }
        "estimate" => {
            // A guess and whether it is held.
            type Guess = (Option<f64>, bool);
            let guess = |field: &str, p: &Option<serde_json::Value>| -> Result<Guess, IoError> {
                let Some(p) = p else { return Ok((None, false)) };
                let g = RawGuess::deserialize(p).map_err(|e| bad(field, e.to_string()))?;
                let locked = g.locked.unwrap_or(false);
                match g.focal_px {
                    None if locked => Err(bad(
                        &format!("{field}.locked"),
                        "needs focal_px, the value to hold".into(),
                    )),
                    None => Ok((None, false)),
                    Some(f) => Ok((
                        Some(within(&format!("{field}.focal_px"), Some(f), FOCAL_PX)?),
                        locked,
                    )),
                }
            };
            let known_length = match &c.known_length {
                None => None,
                Some(k) => {
                    let length = within("camera.known_length.length", Some(k.length), LENGTH)?;
                    if k.between[0] == k.between[1] {
                        return Err(bad(
                            "camera.known_length.between",
                            "must name two different features".into(),
                        ));
                    }
                    Some(KnownLength {
                        between: k.between.clone(),
                        length,
                    })
                }
            };
            // A view with no marks yet (a project just begun) may lack it.
            for (field, view) in [
                ("front.size_px", &raw.front),
                ("profile.size_px", &raw.profile),
            ] {
                match view.size_px {
                    None if view.points.0.is_empty() && view.pts.is_none() => {}
                    None => {
                        return Err(bad(
                            field,
                            "missing: the estimate camera needs each photo's size (its principal point is the centre)".into(),
                        ));
                    }
                    Some([w, h]) if w == 0 || h == 0 => {
                        return Err(bad(field, "must be positive".into()));
                    }
                    Some(_) => {}
                }
            }
            let (front, profile) = (
                guess("camera.front", &c.front)?,
                guess("camera.profile", &c.profile)?,
            );
            CameraSpec::Estimate(EstimateSpec {
                focal_px: [front.0, profile.0],
                locked: [front.1, profile.1],
                known_length,
            })
        }
        other => {
            return Err(bad(
                "camera.model",
                format!(
                    "expected \"estimate\", \"orthogonal-pair\" or \"calibrated-pair\", got \"{other}\""
                ),
            ));
        }
    };
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut points = [BTreeMap::new(), BTreeMap::new()];
    let mut point_sd = [BTreeMap::new(), BTreeMap::new()];
    let mut pts_paths = [None, None];
    for (k, (name, view)) in [("front", &raw.front), ("profile", &raw.profile)]
        .into_iter()
        .enumerate()
    {
        let inside = |field: &str, px: [f64; 2]| -> Result<Point2<f64>, IoError> {
            if !px.iter().all(|c| c.is_finite()) {
                return Err(bad(field, "coordinates must be finite numbers".into()));
            }
            let [w, h] = image_extent(view.size_px);
            if !near_image(px, view.size_px) {
                let image = match view.size_px {
                    Some(_) => format!("the {w} x {h} image"),
                    None => "any image".into(),
                };
                return Err(bad(
                    field,
                    format!("[{}, {}] is far outside {image}", px[0], px[1]),
                ));
            }
            Ok(Point2::new(px[0], px[1]))
        };
        for (feature, (px, sd)) in &view.points.0 {
            let field = format!("{name}.points.{}", key(feature));
            points[k].insert(feature.clone(), inside(&field, *px)?);
            if let Some(sd) = sd {
                point_sd[k].insert(feature.clone(), *sd);
            }
        }
        if let Some(pts) = &view.pts {
            let pts_path = dir.join(pts);
            pts_paths[k] = Some(pts_path.clone());
            let text = read_text(&pts_path, TEXT_LIMIT)?;
            let landmarks = super::pts::parse_pts(&text, &pts_path)?;
            if landmarks.len() != 68 {
                return Err(bad(
                    &format!("{name}.pts"),
                    format!(
                        "{} has {} points; the iBUG markup has 68",
                        pts_path.display(),
                        landmarks.len()
                    ),
                ));
            }
            for (index, feature) in super::pts::ibug68_names() {
                let p = inside(
                    &format!("{name}.pts ({}, point {})", pts_path.display(), index + 1),
                    [landmarks[index].x, landmarks[index].y],
                )?;
                if points[k].insert(feature.clone(), p).is_some() {
                    return Err(bad(
                        &format!("{name}.points.{feature}"),
                        format!("is given twice (in points and as iBUG point {index} of {pts})"),
                    ));
                }
            }
        }
    }
    let landmarks_in = |view: &RawView, name: &str| match &view.landmarks {
        Some(value) => landmarks_of(value, name, view.size_px).map_err(|(field, m)| bad(&field, m)),
        None => Ok(Vec::new()),
    };
    let landmarks = [
        landmarks_in(&raw.front, "front")?,
        landmarks_in(&raw.profile, "profile")?,
    ];
    Ok(ViewsFile {
        camera,
        points,
        point_sd,
        landmarks,
        units,
        side,
        images: [
            raw.front.image.map(|i| dir.join(i)),
            raw.profile.image.map(|i| dir.join(i)),
        ],
        sizes: [raw.front.size_px, raw.profile.size_px],
        pts: pts_paths,
    })
}

/// The width and height of an image of `size_px`, or two thirds of a
/// million pixels where the size is not given.
fn image_extent(size_px: Option<[u32; 2]>) -> [f64; 2] {
    size_px.map_or([2e6 / 3.0; 2], |[w, h]| [f64::from(w), f64::from(h)])
}

/// Whether `px` is where a mark may be: in the image of `size_px`, give or
/// take half of it, or within a million pixels where the size is not given.
fn near_image(px: [f64; 2], size_px: Option<[u32; 2]>) -> bool {
    let [w, h] = image_extent(size_px);
    (-0.5 * w..=1.5 * w).contains(&px[0]) && (-0.5 * h..=1.5 * h).contains(&px[1])
}

/// The `landmarks` of a views file's view `name`: `[vertex, x, y, sd_px]`
/// rows, the pixels within the photo of `size_px` give or take half of it.
/// An error is the field and what is wrong.
fn landmarks_of(
    value: &serde_json::Value,
    name: &str,
    size_px: Option<[u32; 2]>,
) -> Result<Vec<VertexMark>, (String, String)> {
    let rows = value.as_array().ok_or_else(|| {
        let m = "expected an array of [vertex, x, y, sd_px] rows".to_string();
        (format!("{name}.landmarks"), m)
    })?;
    let [w, h] = image_extent(size_px);
    rows.iter()
        .enumerate()
        .map(|(j, row)| {
            let field = format!("{name}.landmarks[{j}]");
            let numbers: Option<Vec<f64>> = row
                .as_array()
                .map(|r| r.iter().map(serde_json::Value::as_f64).collect())
                .unwrap_or(None);
            let Some(&[v, x, y, sd]) = numbers.as_deref() else {
                return Err((field, format!("expected [vertex, x, y, sd_px], got {row}")));
            };
            if !(v.fract() == 0.0 && (0.0..f64::from(u32::MAX)).contains(&v)) {
                return Err((
                    field,
                    format!("the vertex must be a whole number from 0, got {v}"),
                ));
            }
            if !(sd.is_finite() && sd > 0.0) {
                return Err((field, format!("sd_px must be a positive number, got {sd}")));
            }
            if !near_image([x, y], size_px) {
                return Err((
                    field,
                    format!("[{x}, {y}] is not a pixel of the {w} x {h} image"),
                ));
            }
            Ok(VertexMark {
                vertex: v as u32,
                px: Point2::new(x, y),
                sd_px: sd,
            })
        })
        .collect()
}

/// The focal lengths, in pixels, a views file may give.
const FOCAL_PX: (f64, f64) = (1.0, 1e6);
/// The lengths (a baseline, a known length, a camera's distance), in the
/// file's units, a views file may give.
const LENGTH: (f64, f64) = (1e-6, 1e6);

fn pinhole(p: &RawPinhole) -> Result<Camera, String> {
    let nums = [p.fx, p.fy, p.cx, p.cy]
        .into_iter()
        .chain(p.rotation.iter().flatten().copied())
        .chain(p.centre);
    if !nums
        .into_iter()
        .all(|v| v.is_finite() && v.abs() <= LENGTH.1)
    {
        return Err(format!(
            "every number must be finite and within +-{:e}",
            LENGTH.1
        ));
    }
    for (name, f) in [("fx", p.fx), ("fy", p.fy)] {
        if !(FOCAL_PX.0..=FOCAL_PX.1).contains(&f) {
            return Err(format!(
                "{name}: {f:e} is not between {:e} and {:e} pixels",
                FOCAL_PX.0, FOCAL_PX.1
            ));
        }
    }
    let r = Matrix3::from_fn(|i, j| p.rotation[i][j]);
    if (r * r.transpose() - Matrix3::identity()).norm() > 1e-6 || r.determinant() < 0.0 {
        return Err(
            "rotation must be a proper rotation matrix (orthonormal rows: right, down, forward)"
                .into(),
        );
    }
    let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
    let centre = Point3::from(p.centre);
    let t = -(rotation * centre.coords);
    Ok(Camera {
        fx: p.fx,
        fy: p.fy,
        cx: p.cx,
        cy: p.cy,
        camera_from_rig: nalgebra::Isometry3::from_parts(Translation3::from(t), rotation),
    })
}

/// What a views file says is where in its photos: the points of the front
/// and profile photos, those points' own deviations where known, the
/// frontal landmarks.
#[derive(Clone, Copy)]
pub struct Marks<'a> {
    /// Feature name -> pixel.
    pub points: [&'a BTreeMap<String, Point2<f64>>; 2],
    /// Feature name -> standard deviation, pixels ([`ViewsFile::point_sd`]).
    pub point_sd: [&'a BTreeMap<String, f64>; 2],
    /// [`ViewsFile::landmarks`].
    pub landmarks: [&'a [VertexMark]; 2],
}

impl<'a> Marks<'a> {
    /// Points alone, with no deviations of their own and no landmarks.
    pub fn points(points: [&'a BTreeMap<String, Point2<f64>>; 2]) -> Marks<'a> {
        Marks {
            points,
            point_sd: [NO_OWN_SD; 2],
            landmarks: [&[], &[]],
        }
    }
}

impl ViewsFile {
    /// Its marks, for [`views_json`].
    pub fn marks(&self) -> Marks<'_> {
        Marks {
            points: [&self.points[0], &self.points[1]],
            point_sd: [&self.point_sd[0], &self.point_sd[1]],
            landmarks: [&self.landmarks[0], &self.landmarks[1]],
        }
    }
}

/// A views file (the inverse of [`parse_views`]): the cameras as
/// `camera` describes them, the marks of the front and profile photos,
/// image sizes and names (relative to the file) where known. Numbers are
/// written exactly.
pub fn views_json(
    camera: &CameraSpec,
    units: Units,
    side: ProfileSide,
    marks: Marks<'_>,
    sizes: [Option<[u32; 2]>; 2],
    images: [Option<&str>; 2],
) -> String {
    let view = |k: usize| {
        let mut v = serde_json::Map::new();
        if let Some(image) = images[k] {
            v.insert("image".into(), image.into());
        }
        if let Some(size) = sizes[k] {
            v.insert("size_px".into(), serde_json::json!(size));
        }
        if k == 1 {
            let side = match side {
                ProfileSide::Right => "right",
                ProfileSide::Left => "left",
            };
            v.insert("side".into(), side.into());
        }
        let points = marks.points[k]
            .iter()
            .map(|(name, p)| {
                let xy = match marks.point_sd[k].get(name) {
                    Some(sd) => serde_json::json!([p.x, p.y, sd]),
                    None => serde_json::json!([p.x, p.y]),
                };
                (name.clone(), xy)
            })
            .collect();
        v.insert("points".into(), serde_json::Value::Object(points));
        if !marks.landmarks[k].is_empty() {
            let rows = marks.landmarks[k]
                .iter()
                .map(|l| serde_json::json!([l.vertex, l.px.x, l.px.y, l.sd_px]))
                .collect();
            v.insert("landmarks".into(), serde_json::Value::Array(rows));
        }
        serde_json::Value::Object(v)
    };
    let camera = match camera {
        CameraSpec::Pair(c) => serde_json::json!({
            "model": "orthogonal-pair",
            "focal_px": c.focal_px,
            "baseline": c.baseline,
            "units": units.name(),
            "front_principal_px": c.principal_px[0],
            "profile_principal_px": c.principal_px[1],
        }),
        CameraSpec::Calibrated(rig) => {
            let pinhole = |c: &Camera| {
                let r = c.rotation_matrix();
                let centre = c.centre_in_rig();
                serde_json::json!({
                    "fx": c.fx, "fy": c.fy, "cx": c.cx, "cy": c.cy,
                    "rotation": [
                        [r[(0, 0)], r[(0, 1)], r[(0, 2)]],
                        [r[(1, 0)], r[(1, 1)], r[(1, 2)]],
                        [r[(2, 0)], r[(2, 1)], r[(2, 2)]],
                    ],
                    "centre": [centre.x, centre.y, centre.z],
                })
            };
            serde_json::json!({
                "model": "calibrated-pair",
                "units": units.name(),
                "front": pinhole(&rig.front),
                "profile": pinhole(&rig.profile),
            })
        }
        CameraSpec::Estimate(e) => {
            let guess = |k: usize| match e.focal_px[k] {
                Some(f) if e.locked[k] => serde_json::json!({ "focal_px": f, "locked": true }),
                Some(f) => serde_json::json!({ "focal_px": f }),
                None => serde_json::json!({}),
            };
            let mut c = serde_json::json!({
                "model": "estimate",
                "units": units.name(),
                "front": guess(0),
                "profile": guess(1),
            });
            if let Some(k) = &e.known_length {
                c["known_length"] = serde_json::json!({
                    "between": [k.between[0], k.between[1]],
                    "length": k.length,
                });
            }
            c
        }
    };
    let v = serde_json::json!({
        "format": "face-views/1",
        "camera": camera,
        "front": view(0),
        "profile": view(1),
    });
    serde_json::to_string_pretty(&v).unwrap_or_default() + "\n"
}

#[cfg(test)]
mod tests {
    use super::*;

    const EXAMPLE: &str = r#"{
      "format": "face-views/1",
      "camera": {"model": "orthogonal-pair", "focal_px": 2400.0, "baseline": 100.0,
                 "front_principal_px": [1000.0, 1500.0], "profile_principal_px": [1000.0, 1500.0]},
      "front":   { "image": "front.jpg",   "size_px": [2000, 3000],
                   "points": { "nose_tip": [1002.1, 1517.6], "chin": [995.3, 1700.0] } },
      "profile": { "image": "profile.jpg", "size_px": [2000, 3000], "side": "right",
                   "points": { "nose_tip": [1310.4, 1520.2] } }
    }"#;

    #[test]
    fn the_documented_example_parses() {
        let v = parse_views(EXAMPLE, Path::new("/data/views.json")).unwrap();
        assert_eq!(v.units, Units::Cm);
        assert_eq!(v.points[0].len(), 2);
        assert_eq!(v.images[0].as_deref(), Some(Path::new("/data/front.jpg")));
        assert_eq!(
            v.rig().unwrap(),
            Rig::orthogonal_pair(
                2400.0,
                100.0,
                [1000.0, 1500.0],
                [1000.0, 1500.0],
                ProfileSide::Right
            )
        );
    }

    #[test]
    fn landmarks_near_the_users_own_points_are_dropped_and_said() {
        let head = crate::io::output::shipped_head().unwrap();
        let model = &head.model;
        let vertex = |name: &str| model.features[model.feature_index(name).unwrap()].vertex;
        // The chin found (with its deviation), the nose tip the user's own.
        let text = EXAMPLE
            .replace("\"chin\": [995.3, 1700.0]", "\"chin\": [995.3, 1700.0, 12.0]")
            .replace(
                "\"chin\": [995.3, 1700.0, 12.0] }",
                &format!(
                    "\"chin\": [995.3, 1700.0, 12.0] }}, \"landmarks\": [[{}, 1000, 1520, 9], [{}, 996, 1702, 9]]",
                    vertex("nose_tip"),
                    vertex("chin")
                ),
            );
        let mut v = parse_views(&text, Path::new("v.json")).unwrap();
        assert_eq!(v.landmarks[0].len(), 2);
        let said = v
            .drop_landmarks_near_own(model, Path::new("v.json"))
            .unwrap();
        assert_eq!(v.landmarks[0].len(), 1);
        assert_eq!(v.landmarks[0][0].vertex, vertex("chin"));
        assert!(
            said.contains("the 1 near your own points (nose_tip)"),
            "{said}"
        );
        // Nothing more to drop: nothing said.
        assert_eq!(v.drop_landmarks_near_own(model, Path::new("v.json")), None);
        // A file whose points have no deviations tells nothing of which
        // are the user's: its landmarks stay.
        let mut v = parse_views(&text.replace(", 12.0]", "]"), Path::new("v.json")).unwrap();
        assert_eq!(v.drop_landmarks_near_own(model, Path::new("v.json")), None);
        assert_eq!(v.landmarks[0].len(), 2);
    }

    #[test]
    fn errors_name_the_field() {
        let check = |text: String, want: &str| {
            let e = parse_views(&text, Path::new("v.json"))
                .unwrap_err()
                .to_string();
            assert!(
                e.starts_with("v.json:") && e.contains(want),
                "{e} (wanted {want})"
            );
        };
        check(EXAMPLE.replace("face-views/1", "face-views/9"), "format");
        check(
            EXAMPLE.replace(
                "\"chin\": [995.3, 1700.0]",
                "\"chin\": [995.3, 1700.0], \"chin\": [1.0, 2.0]",
            ),
            "given twice",
        );
        check(
            EXAMPLE.replace("[995.3, 1700.0]", "[NaN, 1700.0]"),
            "expected value",
        );
        check(
            EXAMPLE.replace("[995.3, 1700.0]", "[99500.3, 1700.0]"),
            "front.points.chin",
        );
        check(EXAMPLE.replace("2400.0", "-3"), "camera.focal_px");
        check(EXAMPLE.replace("\"right\"", "\"up\""), "profile.side");
        check(EXAMPLE.replace("[995.3, 1700.0]", "\"x\""), "chin");
        check("{ not json".into(), "line 1");
    }

    #[test]
    fn frontal_points_from_a_pts_file() {
        let dir = std::env::temp_dir().join(format!("face-core-pts-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut pts = String::from("version: 1\nn_points: 68\n{\n");
        for i in 0..68 {
            pts.push_str(&format!("{} {}\n", 900 + i, 1400 + i));
        }
        pts.push_str("}\n");
        std::fs::write(dir.join("front.pts"), pts).unwrap();
        let text = EXAMPLE.replace(
            "\"points\": { \"nose_tip\": [1002.1, 1517.6], \"chin\": [995.3, 1700.0] }",
            "\"pts\": \"front.pts\"",
        );
        let v = parse_views(&text, &dir.join("views.json")).unwrap();
        // iBUG point 31 (1-based) is the nose tip: 900 + 30 - 1.
        assert_eq!(v.points[0]["nose_tip"], Point2::new(929.0, 1429.0));
        assert_eq!(
            v.points[0].len(),
            super::super::pts::ibug68_names().len(),
            "every vocabulary feature with an iBUG index"
        );
        assert_eq!(v.points[0].len(), 26);
        let both = EXAMPLE.replace(
            "\"size_px\": [2000, 3000],\n                   \"points\"",
            "\"size_px\": [2000, 3000], \"pts\": \"front.pts\",\n                   \"points\"",
        );
        let e = parse_views(&both, &dir.join("views.json"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("given twice"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_calibrated_pair_equal_to_the_paper_rig() {
        // The right-profile camera of eq. (1): axes right = -z, down = y,
        // forward = x, centre (0, 0, b).
        let text = EXAMPLE.replace(
            r#""camera": {"model": "orthogonal-pair", "focal_px": 2400.0, "baseline": 100.0,
                 "front_principal_px": [1000.0, 1500.0], "profile_principal_px": [1000.0, 1500.0]}"#,
            r#""camera": {"model": "calibrated-pair", "units": "cm",
                 "front": {"fx": 2400, "fy": 2400, "cx": 1000, "cy": 1500,
                           "rotation": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "centre": [100, 0, 0]},
                 "profile": {"fx": 2400, "fy": 2400, "cx": 1000, "cy": 1500,
                           "rotation": [[0, 0, -1], [0, 1, 0], [1, 0, 0]], "centre": [0, 0, 100]}}"#,
        );
        let v = parse_views(&text, Path::new("v.json")).unwrap();
        let paper = Rig::orthogonal_pair(
            2400.0,
            100.0,
            [1000.0, 1500.0],
            [1000.0, 1500.0],
            ProfileSide::Right,
        );
        let p = Point3::new(97.0, -4.0, 103.0);
        let rig = v.rig().unwrap();
        for (a, b) in [(rig.front, paper.front), (rig.profile, paper.profile)] {
            assert!((a.project(&p).unwrap() - b.project(&p).unwrap()).norm() < 1e-9);
        }
        let bad = text.replace(
            "[[0, 0, -1], [0, 1, 0], [1, 0, 0]]",
            "[[0, 0, 2], [0, 1, 0], [1, 0, 0]]",
        );
        let e = parse_views(&bad, Path::new("v.json"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("camera.profile") && e.contains("rotation"),
            "{e}"
        );
    }

    #[test]
    fn written_views_read_back() {
        let v = parse_views(EXAMPLE, Path::new("v.json")).unwrap();
        let write = |camera: &CameraSpec| {
            let text = views_json(
                camera,
                v.units,
                v.side,
                v.marks(),
                v.sizes,
                [Some("front.jpg"), Some("profile.jpg")],
            );
            parse_views(&text, Path::new("v.json")).unwrap()
        };
        let back = write(&v.camera);
        assert_eq!(back.camera, v.camera);
        assert_eq!(back.points, v.points);
        assert_eq!(back.sizes, v.sizes);
        assert_eq!(back.images, v.images);
        // The same rig written as a calibrated pair projects alike.
        let rig = v.rig().unwrap();
        let calibrated = write(&CameraSpec::Calibrated(rig)).rig().unwrap();
        let p = Point3::new(97.0, -4.0, 103.0);
        for view in [crate::camera::View::Front, crate::camera::View::Profile] {
            let (a, b) = (rig.camera(view), calibrated.camera(view));
            assert!((a.project(&p).unwrap() - b.project(&p).unwrap()).norm() < 1e-9);
        }
        let estimate = CameraSpec::Estimate(EstimateSpec {
            focal_px: [Some(3028.0), None],
            locked: [true, false],
            known_length: Some(KnownLength {
                between: ["eye_r_outer".into(), "eye_l_outer".into()],
                length: 9.8,
            }),
        });
        assert_eq!(write(&estimate).camera, estimate);
    }

    #[test]
    fn landmarks_read_back_and_bad_ones_name_their_field() {
        let mut v = parse_views(EXAMPLE, Path::new("v.json")).unwrap();
        assert!(v.landmarks.iter().all(Vec::is_empty));
        let mark = |vertex: u32| VertexMark {
            vertex,
            px: Point2::new(1000.25, 1490.5),
            sd_px: 2.75,
        };
        // Both photos' landmarks (the profile's: its ear).
        v.landmarks = [vec![mark(4021)], vec![mark(7904)]];
        let text = views_json(&v.camera, v.units, v.side, v.marks(), v.sizes, [None, None]);
        let back = parse_views(&text, Path::new("v.json")).unwrap();
        assert_eq!(back.landmarks, v.landmarks);
        assert_eq!(back.views().unwrap().landmarks, v.landmarks);
        // The row inserted before the view's points.
        let landmarks = |view: &str, row: &str| {
            let at = match view {
                "front" => EXAMPLE.find("\"points\""),
                _ => EXAMPLE.rfind("\"points\""),
            };
            let mut text = EXAMPLE.to_string();
            text.insert_str(at.unwrap(), &format!("\"landmarks\": [{row}], "));
            text
        };
        for (view, row, field, says) in [
            (
                "front",
                "[1.5, 10, 10, 1]",
                "front.landmarks[0]",
                "whole number",
            ),
            (
                "front",
                "[-1, 10, 10, 1]",
                "front.landmarks[0]",
                "whole number",
            ),
            ("front", "[7, 10, 10, 0]", "front.landmarks[0]", "sd_px"),
            (
                "front",
                "[7, 1e9, 10, 1]",
                "front.landmarks[0]",
                "not a pixel",
            ),
            ("front", "[7, 10, 10]", "front.landmarks", ""),
            ("profile", "[7, 10, 10, 0]", "profile.landmarks[0]", "sd_px"),
        ] {
            let e = parse_views(&landmarks(view, row), Path::new("v.json"))
                .map(|_| ())
                .unwrap_err()
                .to_string();
            assert!(e.contains(field), "{row}: {e}");
            assert!(e.contains(says), "{row}: {e}");
        }
    }

    #[test]
    fn a_points_own_deviation_reads_back_and_a_bad_one_is_named() {
        let text = EXAMPLE.replace(
            "\"chin\": [995.3, 1700.0]",
            "\"chin\": [995.3, 1700.0, 6.5]",
        );
        let v = parse_views(&text, Path::new("v.json")).unwrap();
        assert_eq!(v.points[0]["chin"], Point2::new(995.3, 1700.0));
        assert_eq!(v.point_sd[0].get("chin"), Some(&6.5));
        assert_eq!(v.point_sd[0].len(), 1);
        let again = views_json(&v.camera, v.units, v.side, v.marks(), v.sizes, [None, None]);
        let back = parse_views(&again, Path::new("v.json")).unwrap();
        assert_eq!(back.point_sd, v.point_sd);
        assert_eq!(back.points, v.points);
        for sd in ["0", "-1", "-0.5"] {
            let bad = EXAMPLE.replace(
                "\"chin\": [995.3, 1700.0]",
                &format!("\"chin\": [995.3, 1700.0, {sd}]"),
            );
            let e = parse_views(&bad, Path::new("v.json"))
                .unwrap_err()
                .to_string();
            assert!(e.contains("chin") && e.contains("sd_px"), "{sd}: {e}");
        }
    }

    const ESTIMATE: &str = r#"{
      "format": "face-views/1",
      "camera": {
        "model": "estimate",
        "units": "cm",
        "front":   { "focal_px": 3028.0 },
        "profile": { },
        "known_length": { "between": ["eye_r_outer", "eye_l_outer"], "length": 9.8 }
      },
      "front":   { "size_px": [3024, 4032], "points": { "nose_tip": [1502.1, 2017.6] } },
      "profile": { "size_px": [3024, 4032], "side": "right", "points": { "nose_tip": [1910.4, 2020.2] } }
    }"#;

    #[test]
    fn the_estimate_camera_parses_as_documented() {
        let v = parse_views(ESTIMATE, Path::new("v.json")).unwrap();
        let CameraSpec::Estimate(e) = &v.camera else {
            panic!("{:?}", v.camera)
        };
        assert_eq!(e.focal_px, [Some(3028.0), None]);
        assert_eq!(e.known_length.as_ref().unwrap().length, 9.8);
        assert!(v.rig().is_none() && v.views().is_none());
        let check = |text: String, want: &str| {
            let e = parse_views(&text, Path::new("v.json"))
                .unwrap_err()
                .to_string();
            assert!(e.contains(want), "{e} (wanted {want})");
        };
        check(
            ESTIMATE.replace("\"size_px\": [3024, 4032], \"side\"", "\"side\""),
            "profile.size_px",
        );
        check(ESTIMATE.replace("3028.0", "-1"), "camera.front.focal_px");
        check(
            ESTIMATE.replace("\"length\": 9.8", "\"length\": 0"),
            "camera.known_length.length",
        );
        check(
            ESTIMATE.replace("[\"eye_r_outer\", \"eye_l_outer\"]", "[\"chin\", \"chin\"]"),
            "camera.known_length.between",
        );
        check(
            ESTIMATE.replace("{ \"focal_px\": 3028.0 }", "{ \"focal\": 3028.0 }"),
            "camera.front",
        );
        check(
            ESTIMATE.replace("\"estimate\"", "\"guess\""),
            "camera.model",
        );
    }
}
