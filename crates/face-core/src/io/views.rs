//! The views file, format `face-views/1` (JSON): the camera and the marks
//! of both photos. See `docs/formats.md`.
use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

use nalgebra::{Matrix3, Point2, Point3, Rotation3, Translation3, UnitQuaternion};
use serde::Deserialize;
use serde::de::{self, MapAccess, Visitor};

use super::{IoError, read_to_string};
use crate::adapt::Views;
use crate::camera::{Camera, ProfileSide, Rig};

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
    /// Cameras and marks.
    pub views: Views,
    /// Unit of the baseline, the 3D points and OBJ output.
    pub units: Units,
    /// Which side the profile shows.
    pub side: ProfileSide,
    /// The photos, resolved against the file's directory, if named.
    pub images: [Option<PathBuf>; 2],
    /// Image sizes in pixels, if given.
    pub sizes: [Option<[u32; 2]>; 2],
    /// The camera as written, for an `orthogonal-pair` file.
    pub pair: Option<PairCamera>,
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
struct Raw {
    format: String,
    camera: RawCamera,
    front: RawView,
    profile: RawView,
}

#[derive(Deserialize)]
struct RawCamera {
    model: String,
    focal_px: Option<f64>,
    baseline: Option<f64>,
    front_principal_px: Option<[f64; 2]>,
    profile_principal_px: Option<[f64; 2]>,
    units: Option<String>,
    front: Option<RawPinhole>,
    profile: Option<RawPinhole>,
}

#[derive(Deserialize)]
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
struct RawView {
    image: Option<String>,
    size_px: Option<[u32; 2]>,
    side: Option<String>,
    /// An iBUG-68 `.pts` file (frontal view), relative to the views file.
    pts: Option<String>,
    #[serde(default)]
    points: Points,
}

/// Feature name -> pixel, refusing a name given twice (JSON parsers
/// usually let the last one win silently).
#[derive(Default)]
struct Points(BTreeMap<String, [f64; 2]>);

impl<'de> Deserialize<'de> for Points {
    fn deserialize<D: de::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Points;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("an object of feature name -> [x, y] in pixels")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Points, A::Error> {
                let mut out = BTreeMap::new();
                while let Some(name) = map.next_key::<String>()? {
                    let value: [f64; 2] = map
                        .next_value()
                        .map_err(|e| de::Error::custom(format!("point '{name}': {e}")))?;
                    if out.insert(name.clone(), value).is_some() {
                        return Err(de::Error::custom(format!(
                            "feature '{name}' is given twice"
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
    parse_views(&read_to_string(path)?, path)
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
    let pair = |field: &str, v: Option<[f64; 2]>| -> Result<[f64; 2], IoError> {
        let v = v.ok_or_else(|| bad(field, "missing".into()))?;
        if v.iter().all(|c| c.is_finite()) {
            Ok(v)
        } else {
            Err(bad(field, "must be two finite numbers".into()))
        }
    };
    let c = &raw.camera;
    let mut orthogonal = None;
    let rig = match c.model.as_str() {
        "orthogonal-pair" => {
            let camera = PairCamera {
                focal_px: positive("camera.focal_px", c.focal_px)?,
                baseline: positive("camera.baseline", c.baseline)?,
                units,
                side,
                principal_px: [
                    pair("camera.front_principal_px", c.front_principal_px)?,
                    pair("camera.profile_principal_px", c.profile_principal_px)?,
                ],
            };
            orthogonal = Some(camera);
            camera.rig()
        }
        "calibrated-pair" => {
            let cam = |field: &str, p: &Option<RawPinhole>| -> Result<Camera, IoError> {
                let p = p.as_ref().ok_or_else(|| bad(field, "missing".into()))?;
                pinhole(p).map_err(|m| bad(field, m))
            };
            Rig {
                front: cam("camera.front", &c.front)?,
                profile: cam("camera.profile", &c.profile)?,
            }
        }
        other => {
            return Err(bad(
                "camera.model",
                format!("expected \"orthogonal-pair\" or \"calibrated-pair\", got \"{other}\""),
            ));
        }
    };
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut points = [BTreeMap::new(), BTreeMap::new()];
    for (k, (name, view)) in [("front", &raw.front), ("profile", &raw.profile)]
        .into_iter()
        .enumerate()
    {
        for (feature, px) in &view.points.0 {
            let field = format!("{name}.points.{feature}");
            if !px.iter().all(|c| c.is_finite()) {
                return Err(bad(&field, "coordinates must be finite numbers".into()));
            }
            if let Some([w, h]) = view.size_px {
                let (w, h) = (w as f64, h as f64);
                if px[0] < -0.5 * w || px[0] > 1.5 * w || px[1] < -0.5 * h || px[1] > 1.5 * h {
                    return Err(bad(
                        &field,
                        format!("[{}, {}] is far outside the {w} x {h} image", px[0], px[1]),
                    ));
                }
            }
            points[k].insert(feature.clone(), Point2::new(px[0], px[1]));
        }
        if let Some(pts) = &view.pts {
            let pts_path = dir.join(pts);
            let text = read_to_string(&pts_path)?;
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
                let p = landmarks[index];
                if points[k].insert(feature.clone(), p).is_some() {
                    return Err(bad(
                        &format!("{name}.points.{feature}"),
                        format!("is given twice (in points and as iBUG point {index} of {pts})"),
                    ));
                }
            }
        }
    }
    let [front, profile] = points;
    Ok(ViewsFile {
        views: Views {
            rig,
            front,
            profile,
        },
        units,
        side,
        images: [
            raw.front.image.map(|i| dir.join(i)),
            raw.profile.image.map(|i| dir.join(i)),
        ],
        sizes: [raw.front.size_px, raw.profile.size_px],
        pair: orthogonal,
    })
}

fn pinhole(p: &RawPinhole) -> Result<Camera, String> {
    let nums = [p.fx, p.fy, p.cx, p.cy]
        .into_iter()
        .chain(p.rotation.iter().flatten().copied())
        .chain(p.centre);
    if !nums.into_iter().all(f64::is_finite) || p.fx <= 0.0 || p.fy <= 0.0 {
        return Err("fx, fy must be positive and every number finite".into());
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

/// A views file for an orthogonal pair (the inverse of [`parse_views`]):
/// the marks of the front and profile photos, image sizes and names
/// (relative to the file) where known. Coordinates are written exactly.
pub fn views_json(
    camera: &PairCamera,
    points: [&BTreeMap<String, Point2<f64>>; 2],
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
            let side = match camera.side {
                ProfileSide::Right => "right",
                ProfileSide::Left => "left",
            };
            v.insert("side".into(), side.into());
        }
        let marks = points[k]
            .iter()
            .map(|(name, p)| (name.clone(), serde_json::json!([p.x, p.y])))
            .collect();
        v.insert("points".into(), serde_json::Value::Object(marks));
        serde_json::Value::Object(v)
    };
    let v = serde_json::json!({
        "format": "face-views/1",
        "camera": {
            "model": "orthogonal-pair",
            "focal_px": camera.focal_px,
            "baseline": camera.baseline,
            "units": camera.units.name(),
            "front_principal_px": camera.principal_px[0],
            "profile_principal_px": camera.principal_px[1],
        },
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
        assert_eq!(v.views.front.len(), 2);
        assert_eq!(v.images[0].as_deref(), Some(Path::new("/data/front.jpg")));
        assert_eq!(
            v.views.rig,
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
        assert_eq!(v.views.front["nose_tip"], Point2::new(929.0, 1429.0));
        assert_eq!(
            v.views.front.len(),
            super::super::pts::ibug68_names().len(),
            "every vocabulary feature with an iBUG index"
        );
        assert_eq!(v.views.front.len(), 26);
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
        for (a, b) in [
            (v.views.rig.front, paper.front),
            (v.views.rig.profile, paper.profile),
        ] {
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
        let pair = v.pair.unwrap();
        assert_eq!(pair.rig(), v.views.rig);
        let text = views_json(
            &pair,
            [&v.views.front, &v.views.profile],
            v.sizes,
            [Some("front.jpg"), Some("profile.jpg")],
        );
        let back = parse_views(&text, Path::new("v.json")).unwrap();
        assert_eq!(back.views, v.views);
        assert_eq!(back.pair, v.pair);
        assert_eq!(back.sizes, v.sizes);
        assert_eq!(back.images, v.images);
    }
}
