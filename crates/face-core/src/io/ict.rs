//! The ICT-FaceKit light head model (MIT licence, USC Institute for Creative
//! Technologies), as laid out in `shared/data/ict-facekit`: the neutral mesh,
//! 100 identity modes and the project's feature vocabulary.
use std::path::{Path, PathBuf};

use nalgebra::Point3;
use serde::Deserialize;

use super::IoError;
use super::read::{DATA_LIMIT, read_bytes, read_text};
use crate::model::{Feature, Mesh, SeenIn, Side};

/// Vertices covered by the shape modes: face (0..=9408), head and neck (9409..=11247).
pub const MODE_VERTICES: usize = 11248;

/// The ICT-FaceKit data, cut to the vertices the modes cover.
#[derive(Clone, Debug)]
pub struct IctData {
    /// The neutral head: the first [`MODE_VERTICES`] vertices and the faces among them.
    pub neutral: Mesh,
    /// Identity modes, `[mode][vertex][xyz]` offsets in cm.
    pub identity_modes: Vec<f32>,
    /// Number of identity modes.
    pub mode_count: usize,
    /// Expression offsets, `[expression][vertex][xyz]`, cm.
    pub expression_modes: Vec<f32>,
    /// The expressions' names (ARKit's blendshape names), in order.
    pub expression_names: Vec<String>,
    /// The feature vocabulary with the ICT vertex of each feature.
    pub features: Vec<IctFeature>,
}

/// One entry of `features.json`.
#[derive(Clone, Debug, PartialEq)]
pub struct IctFeature {
    /// The feature.
    pub feature: Feature,
    /// 0-based index in the iBUG-68 markup, where the feature is one of those points.
    pub ibug68: Option<u32>,
}

#[derive(Deserialize)]
struct FeaturesFile {
    features: Vec<FeatureEntry>,
}

#[derive(Deserialize)]
struct ModesFile {
    expression_modes: ExpressionEntry,
}

#[derive(Deserialize)]
struct ExpressionEntry {
    names: Vec<String>,
}

#[derive(Deserialize)]
struct FeatureEntry {
    name: String,
    ict_vertex: u32,
    ibug68: Option<u32>,
    side: String,
}

/// Finds `shared/data/ict-facekit` beside the project: `$FACEADAPT_ICT_DIR`
/// (if it holds the data), else the first ancestor of this crate's directory (or of the current
/// directory) that has `shared/data/ict-facekit`.
pub fn locate() -> Option<PathBuf> {
    let has_data = |d: &Path| d.join("generic_neutral_mesh.obj").is_file();
    if let Some(dir) = std::env::var_os("FACEADAPT_ICT_DIR") {
        return Some(PathBuf::from(dir)).filter(|d| has_data(d));
    }
    let starts = [
        Some(PathBuf::from(env!("CARGO_MANIFEST_DIR"))),
        std::env::current_dir().ok(),
    ];
    starts.into_iter().flatten().find_map(|start| {
        start
            .ancestors()
            .map(|a| a.join("shared/data/ict-facekit"))
            .find(|d| has_data(d))
    })
}

impl IctData {
    /// Loads the data from a directory laid out as `shared/data/ict-facekit`.
    pub fn load(dir: &Path) -> Result<IctData, IoError> {
        let full = super::obj::read_obj(&dir.join("generic_neutral_mesh.obj"))?;
        let neutral = cut_mesh(&full, MODE_VERTICES);
        let modes_path = dir.join("identity_modes.f32");
        let bytes = read_bytes(&modes_path, DATA_LIMIT)?;
        let per_mode = MODE_VERTICES * 3;
        if bytes.len() % (4 * per_mode) != 0 {
            return Err(IoError::parse(
                &modes_path,
                0,
                format!(
                    "size {} is not a whole number of modes of {MODE_VERTICES} vertices",
                    bytes.len()
                ),
            ));
        }
        let identity_modes = crate::modes::f32s(&bytes);
        let mode_count = identity_modes.len() / per_mode;
        let expressions_path = dir.join("expression_modes.f32");
        let expression_modes = crate::modes::f32s(&read_bytes(&expressions_path, DATA_LIMIT)?);
        let json_path = dir.join("modes.json");
        let json: ModesFile = serde_json::from_str(&read_text(&json_path, DATA_LIMIT)?)
            .map_err(|e| IoError::parse(&json_path, e.line(), e.to_string()))?;
        let expression_names = json.expression_modes.names;
        if expression_modes.len() != expression_names.len() * per_mode {
            return Err(IoError::parse(
                &expressions_path,
                0,
                format!(
                    "{} numbers are not the {} named expressions of {MODE_VERTICES} vertices",
                    expression_modes.len(),
                    expression_names.len()
                ),
            ));
        }
        let features_path = dir.join("features.json");
        let file: FeaturesFile = serde_json::from_str(&read_text(&features_path, DATA_LIMIT)?)
            .map_err(|e| IoError::parse(&features_path, e.line(), e.to_string()))?;
        let features = file
            .features
            .into_iter()
            .map(|e| {
                let side = match e.side.as_str() {
                    "mid" => Side::Mid,
                    "r" => Side::Right,
                    "l" => Side::Left,
                    other => {
                        return Err(IoError::parse(
                            &features_path,
                            0,
                            format!("feature '{}': side '{other}' is not mid, r or l", e.name),
                        ));
                    }
                };
                let back = e.name == "head_back";
                Ok(IctFeature {
                    feature: Feature {
                        name: e.name,
                        vertex: e.ict_vertex,
                        side,
                        // The upstream vocabulary has no `seen_in`: the back
                        // of the skull is the one point a frontal photo hides.
                        seen_in: SeenIn {
                            front: !back,
                            profile: true,
                        },
                    },
                    ibug68: e.ibug68,
                })
            })
            .collect::<Result<_, _>>()?;
        Ok(IctData {
            neutral,
            identity_modes,
            mode_count,
            expression_modes,
            expression_names,
            features,
        })
    }

    /// The neutral head plus `sum_k weights[k] * mode_k` (cm, model frame).
    pub fn person(&self, weights: &[f64]) -> Vec<Point3<f64>> {
        let mut out = self.neutral.positions.clone();
        let per_mode = MODE_VERTICES * 3;
        for (k, &w) in weights.iter().enumerate().take(self.mode_count) {
            let mode = &self.identity_modes[k * per_mode..(k + 1) * per_mode];
            for (p, d) in out.iter_mut().zip(mode.chunks_exact(3)) {
                p.x += w * d[0] as f64;
                p.y += w * d[1] as f64;
                p.z += w * d[2] as f64;
            }
        }
        out
    }

    /// The identity modes, quantised as a model holds them.
    pub fn modes(&self) -> Result<crate::modes::Modes, crate::modes::ModesError> {
        crate::modes::Modes::from_mode_major(self.mode_count, MODE_VERTICES, &self.identity_modes)
    }

    /// The expressions, quantised as a model holds them.
    pub fn expressions(
        &self,
    ) -> Result<crate::expressions::Expressions, Box<dyn std::error::Error + Send + Sync>> {
        let count = self.expression_names.len();
        let offsets =
            crate::modes::Modes::from_mode_major(count, MODE_VERTICES, &self.expression_modes)?;
        Ok(crate::expressions::Expressions::new(
            self.expression_names.clone(),
            offsets,
        )?)
    }

    /// The expression `k`'s offsets as the data give them (cm).
    pub fn expression(&self, k: usize) -> Vec<nalgebra::Vector3<f64>> {
        let per_mode = MODE_VERTICES * 3;
        self.expression_modes[k * per_mode..(k + 1) * per_mode]
            .chunks_exact(3)
            .map(|d| nalgebra::Vector3::new(d[0] as f64, d[1] as f64, d[2] as f64))
            .collect()
    }

    /// The vocabulary as model features.
    pub fn model_features(&self) -> Vec<Feature> {
        self.features.iter().map(|f| f.feature.clone()).collect()
    }
}

/// The first `keep` vertices of a mesh and the triangles among them.
pub fn cut_mesh(mesh: &Mesh, keep: usize) -> Mesh {
    let keep_tri: Vec<bool> = mesh
        .triangles
        .iter()
        .map(|t| t.iter().all(|&v| (v as usize) < keep))
        .collect();
    let triangles = mesh
        .triangles
        .iter()
        .zip(&keep_tri)
        .filter(|(_, k)| **k)
        .map(|(t, _)| *t)
        .collect();
    let uvs = mesh.uvs.as_ref().map(|uv| crate::model::MeshUvs {
        texcoords: uv.texcoords.clone(),
        triangles: uv
            .triangles
            .iter()
            .zip(&keep_tri)
            .filter(|(_, k)| **k)
            .map(|(t, _)| *t)
            .collect(),
    });
    Mesh {
        positions: mesh.positions[..keep.min(mesh.positions.len())].to_vec(),
        triangles,
        uvs,
    }
}
