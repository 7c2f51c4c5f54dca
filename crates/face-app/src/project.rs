//! The project file, format `face-project/1` (JSON): a `face-views/1` views
//! object (photo paths relative to the project file) plus what the views
//! format has no field for: features marked as not visible, and app
//! settings. The app also opens plain views files.
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use face_core::io::read::{TEXT_LIMIT, read_text};
use face_core::io::resolve::focal_guesses;
use face_core::io::views::{CameraSpec, Marks, parse_views, views_json};
use serde::{Deserialize, Serialize};

use crate::document::{CameraMode, Document, EstimateSetup, Mark, VIEWS, default_camera, slot};

/// App settings saved with a project.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct Settings {
    /// Which mesh is drawn over the photos and in the 3D view.
    pub stage: Shown,
    /// Draw the wireframe over the photos.
    pub wireframe: bool,
    /// Write every feature's name beside it (not only on hover).
    pub names: bool,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            stage: Shown::Full,
            wireframe: true,
            names: false,
        }
    }
}

/// The mesh shown: after the rigid step, the prior, or the parts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Shown {
    /// Rigid adaptation only (the paper's Figure 4a).
    Rigid,
    /// Rigid, then the identity prior (the head's shape modes).
    Prior,
    /// Rigid, prior and the parts (Figure 4b).
    Full,
}

impl Shown {
    /// The stage to adapt to show this mesh: the full adaptation holds the
    /// rigid mesh too; the prior's mesh is its own run.
    pub fn adapted(self) -> face_core::adapt::Stage {
        match self {
            Shown::Prior => face_core::adapt::Stage::Prior,
            Shown::Rigid | Shown::Full => face_core::adapt::Stage::Full,
        }
    }
}

/// A read project.
#[derive(Debug)]
pub struct Project {
    /// The document.
    pub doc: Document,
    /// Its settings (the defaults for a views file).
    pub settings: Settings,
    /// A project file (else a plain views file, which saving does not overwrite).
    pub is_project: bool,
    /// For a recovery file: the project file the unsaved work belongs to.
    pub recovers: Option<PathBuf>,
}

#[derive(Deserialize)]
struct Raw {
    format: String,
    views: serde_json::Value,
    #[serde(default)]
    hidden: BTreeMap<String, Vec<String>>,
    #[serde(default)]
    settings: Option<Settings>,
    #[serde(default)]
    recovers: Option<PathBuf>,
}

/// Reads a project or a views file (told apart by their `format`).
pub fn read_project(path: &Path) -> Result<Project, String> {
    let text = read_text(path, TEXT_LIMIT).map_err(|e| e.to_string())?;
    parse_project(&text, path)
}

/// Parses a project or views file's text; `path` anchors the photo paths.
pub fn parse_project(text: &str, path: &Path) -> Result<Project, String> {
    let value: serde_json::Value =
        serde_json::from_str(text).map_err(|e| format!("{}:{}: {e}", path.display(), e.line()))?;
    let format = value.get("format").and_then(|f| f.as_str()).unwrap_or("");
    let is_project = format == "face-project/1";
    let (views, hidden, settings, recovers) = match format {
        "face-views/1" => (text.to_string(), BTreeMap::new(), Settings::default(), None),
        "face-project/1" => {
            let raw: Raw =
                serde_json::from_value(value).map_err(|e| format!("{}: {e}", path.display()))?;
            debug_assert_eq!(raw.format, "face-project/1");
            (
                raw.views.to_string(),
                raw.hidden,
                raw.settings.unwrap_or_default(),
                raw.recovers,
            )
        }
        other => {
            return Err(format!(
                "{}: format: expected \"face-project/1\" or \"face-views/1\", got \"{other}\"",
                path.display()
            ));
        }
    };
    let file = parse_views(&views, path).map_err(|e| e.to_string())?;
    let mut doc = Document {
        photos: file.images.clone(),
        sizes: file.sizes,
        landmarks: file.landmarks.clone(),
        found_sd: [0, 1].map(|k| {
            (file.point_sd[k].iter())
                .filter_map(|(name, sd)| Some((name.clone(), (*file.points[k].get(name)?, *sd))))
                .collect()
        }),
        ..Document::default()
    };
    doc.camera = file.pair().unwrap_or_else(|| default_camera(file.sizes));
    doc.camera.units = file.units;
    doc.camera.side = file.side;
    let guesses = focal_guesses(&file);
    doc.estimate.focal_px = [guesses[0].0, guesses[1].0];
    doc.mode = match &file.camera {
        CameraSpec::Pair(_) => CameraMode::Pair,
        CameraSpec::Calibrated(rig) => CameraMode::Calibrated(*rig),
        CameraSpec::Estimate(e) => {
            doc.estimate = EstimateSetup {
                focal_px: doc.estimate.focal_px,
                locked: e.locked,
                known_length: e.known_length.clone(),
                use_known_length: e.known_length.is_some(),
            };
            CameraMode::Estimate
        }
    };
    for view in VIEWS {
        let marks = &mut doc.marks[slot(view)];
        for (name, p) in &file.points[slot(view)] {
            marks.insert(name.clone(), Mark::At(*p));
        }
        for name in hidden.get(&view.to_string()).into_iter().flatten() {
            if marks.insert(name.clone(), Mark::Hidden).is_some() {
                return Err(format!(
                    "{}: hidden.{view}: \"{name}\" is also placed",
                    path.display()
                ));
            }
        }
    }
    Ok(Project {
        doc,
        settings,
        is_project,
        recovers,
    })
}

/// The views file (`face-views/1`) of `doc`, to be written at `path`: the
/// photos' paths relative to it.
pub fn views_file_json(doc: &Document, path: &Path) -> String {
    let dir = path.parent().unwrap_or(Path::new("."));
    let names: Vec<Option<String>> = doc
        .photos
        .iter()
        .map(|p| p.as_deref().map(|p| relative(p, dir)))
        .collect();
    views_json(
        &doc.spec(),
        doc.camera.units,
        doc.camera.side,
        Marks {
            points: [&doc.placed(VIEWS[0]), &doc.placed(VIEWS[1])],
            point_sd: [&doc.point_sd(VIEWS[0]), &doc.point_sd(VIEWS[1])],
            landmarks: [&doc.landmarks[0], &doc.landmarks[1]],
        },
        doc.sizes,
        [names[0].as_deref(), names[1].as_deref()],
    )
}

/// The project file text for `doc`, to be written at `path`; a recovery
/// file names the project it `recovers`.
pub fn project_json(
    doc: &Document,
    settings: &Settings,
    path: &Path,
    recovers: Option<&Path>,
) -> String {
    let views = views_file_json(doc, path);
    let views: serde_json::Value = serde_json::from_str(&views).unwrap_or_default();
    let hidden: BTreeMap<String, Vec<&String>> = VIEWS
        .iter()
        .map(|&v| {
            let names = doc.marks[slot(v)]
                .iter()
                .filter(|(_, m)| **m == Mark::Hidden)
                .map(|(n, _)| n)
                .collect();
            (v.to_string(), names)
        })
        .collect();
    let mut v = serde_json::json!({
        "format": "face-project/1",
        "views": views,
        "hidden": hidden,
        "settings": settings,
    });
    if let Some(p) = recovers {
        v["recovers"] = p.to_string_lossy().into();
    }
    serde_json::to_string_pretty(&v).unwrap_or_default() + "\n"
}

/// `path` relative to `dir` where it lies inside it, else absolute.
fn relative(path: &Path, dir: &Path) -> String {
    let abs = |p: &Path| std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    let (p, d) = (abs(path), abs(dir));
    let shown: PathBuf = p.strip_prefix(&d).map_or(p.clone(), Path::to_path_buf);
    shown.to_string_lossy().replace('\\', "/")
}

#[cfg(test)]
mod tests {
    use super::*;
    use face_core::camera::View;
    use nalgebra::Point2;

    #[test]
    fn a_project_reads_back_as_written() {
        let dir = std::env::temp_dir().join(format!("faceadapt-project-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("photos")).unwrap();
        let mut doc = Document::default();
        doc.photos[0] = Some(dir.join("photos/front.jpg"));
        doc.sizes[0] = Some([800, 1200]);
        doc.marks[0].insert(
            "nose_tip".into(),
            Mark::At(Point2::new(401.123456789, 600.5)),
        );
        doc.marks[1].insert("ear_r".into(), Mark::Hidden);
        // A found point's deviation, and one of a point moved since.
        doc.found_sd[0].insert("nose_tip".into(), (Point2::new(401.123456789, 600.5), 7.25));
        doc.found_sd[0].insert("chin".into(), (Point2::new(1.0, 2.0), 3.0));
        doc.marks[0].insert("chin".into(), Mark::At(Point2::new(5.0, 6.0)));
        let settings = Settings {
            names: true,
            ..Settings::default()
        };
        let path = dir.join("p.faceproj.json");
        let text = project_json(&doc, &settings, &path, None);
        assert!(text.contains("\"image\": \"photos/front.jpg\""), "{text}");
        let back = parse_project(&text, &path).unwrap();
        assert_eq!(back.settings, settings);
        assert_eq!(back.doc.marks, doc.marks);
        assert_eq!(back.doc.sizes, doc.sizes);
        assert_eq!(back.doc.mode, doc.mode);
        assert_eq!(back.doc.point_sd(View::Front), doc.point_sd(View::Front));
        assert_eq!(back.doc.point_sd(View::Front).len(), 1);
        // The pair's numbers are saved where the pair is what is used.
        let mut pair = doc.clone();
        pair.mode = CameraMode::Pair;
        pair.camera.focal_px = 1234.5;
        let text = project_json(&pair, &settings, &path, None);
        let again = parse_project(&text, &path).unwrap();
        assert_eq!((again.doc.mode, again.doc.camera), (pair.mode, pair.camera));
        assert_eq!(
            back.doc.photos[0]
                .as_deref()
                .map(std::path::absolute)
                .map(Result::unwrap),
            Some(dir.join("photos/front.jpg"))
        );
        assert_eq!(back.doc.placed(View::Front).len(), 2);
        assert!(back.doc.placed(View::Profile).is_empty());
    }

    #[test]
    fn broken_files_name_the_file_and_the_field() {
        let p = Path::new("x.json");
        let e = parse_project("{\"format\": \"face-project/1\",", p).unwrap_err();
        assert!(e.starts_with("x.json:1:"), "{e}");
        let e = parse_project("{\"format\": \"other\"}", p).unwrap_err();
        assert!(e.contains("format"), "{e}");
        let e = parse_project(
            r#"{"format": "face-project/1", "views": {"format": "face-views/1",
            "camera": {"model": "orthogonal-pair", "focal_px": -1, "baseline": 1,
            "front_principal_px": [1, 1], "profile_principal_px": [1, 1]},
            "front": {}, "profile": {}}}"#,
            p,
        )
        .unwrap_err();
        assert!(e.contains("camera.focal_px"), "{e}");
    }
}
