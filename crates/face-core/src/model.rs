//! The generic model: a mesh plus named feature nodes, face parts and the
//! border nodes between them, validated on construction.
use std::collections::{BTreeMap, BTreeSet};

use nalgebra::Point3;

use crate::border::BorderWeights;
use crate::camera::{ProfileSide, View};
use crate::expressions::Expressions;
use crate::io::quoted;
use crate::modes::Modes;
use crate::symmetry::{Plane, model_plane};

/// The RMS distance of points from their centroid (0 for none).
pub(crate) fn rms_radius(points: &[Point3<f64>]) -> f64 {
    let n = points.len().max(1) as f64;
    let c = points
        .iter()
        .map(|p| p.coords)
        .sum::<nalgebra::Vector3<f64>>()
        / n;
    (points
        .iter()
        .map(|p| (p.coords - c).norm_squared())
        .sum::<f64>()
        / n)
        .sqrt()
}

/// A triangle mesh in the model's own frame and units.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    /// Vertex positions.
    pub positions: Vec<Point3<f64>>,
    /// Triangles as indices into `positions`, counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
    /// Texture coordinates, indexed per triangle corner (seams keep their own UVs).
    pub uvs: Option<MeshUvs>,
}

/// Texture coordinates of a [`Mesh`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeshUvs {
    /// The UV pairs (u right, v up, as in OBJ).
    pub texcoords: Vec<[f32; 2]>,
    /// For each mesh triangle, the index of each corner's UV.
    pub triangles: Vec<[u32; 3]>,
}

/// Where a feature lies on the face; `Right` and `Left` are the subject's own.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Side {
    /// On the midsagittal plane.
    Mid,
    /// The subject's right.
    Right,
    /// The subject's left.
    Left,
}

/// A named feature node of the model.
#[derive(Clone, Debug, PartialEq)]
pub struct Feature {
    /// Name from the feature vocabulary (e.g. `nose_tip`).
    pub name: String,
    /// The mesh vertex that carries it.
    pub vertex: u32,
    /// Where it lies on the face.
    pub side: Side,
    /// The views it can be seen in at all (the vocabulary's `seen_in`).
    pub seen_in: SeenIn,
}

/// The views a feature can be seen in at all: the back of the head has
/// no place in a frontal photo.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SeenIn {
    /// In a frontal photo.
    pub front: bool,
    /// In a profile photo (of its side, or either for a midline point).
    pub profile: bool,
}

impl Default for SeenIn {
    fn default() -> Self {
        SeenIn {
            front: true,
            profile: true,
        }
    }
}

impl Feature {
    /// Whether a photo of `view` normally shows the feature: a frontal one
    /// every point it can be seen in; a profile one on `side` the midline
    /// and that side's points.
    pub fn visible(&self, view: View, side: ProfileSide) -> bool {
        match view {
            View::Front => self.seen_in.front,
            View::Profile => {
                self.seen_in.profile
                    && matches!(
                        (self.side, side),
                        (Side::Mid, _)
                            | (Side::Right, ProfileSide::Right)
                            | (Side::Left, ProfileSide::Left)
                    )
            }
        }
    }
}

/// A face part as defined by a user: its feature nodes and its vertices.
#[derive(Clone, Debug, PartialEq)]
pub struct PartDef {
    /// Name (e.g. `nose`).
    pub name: String,
    /// Names of the features whose nodes drive it (at least three).
    pub features: Vec<String>,
    /// Mesh vertices the part's transform moves.
    pub vertices: Vec<u32>,
}

/// A validated face part.
#[derive(Clone, Debug, PartialEq)]
pub struct Part {
    /// Name.
    pub name: String,
    /// Indices into [`Model::features`].
    pub features: Vec<usize>,
    /// Mesh vertices it moves.
    pub vertices: Vec<u32>,
}

/// The largest mesh coordinate a model may have, in its units (a head in
/// millimetres spans a few hundred; beyond this a float written as `f32`
/// would lose the face).
pub const MAX_COORDINATE: f64 = 1e6;

/// The most vertices a model may have. Preparing one (the border's
/// harmonic weights) takes about 9 s and 1.7 GB per million vertices with
/// the shipped head's nine parts (docs/reliability.md); a denser mesh
/// follows a coarse model through [`crate::binding::Binding`].
pub const MAX_VERTICES: usize = 1_500_000;

/// The most triangles a model may have: four times [`MAX_VERTICES`] (a
/// closed mesh has about twice as many triangles as vertices).
pub const MAX_TRIANGLES: usize = 4 * MAX_VERTICES;

/// What is wrong with a model definition.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ModelError {
    /// The mesh has no vertex or no triangle, or a position that is not
    /// finite or beyond [`MAX_COORDINATE`].
    #[error("{0}")]
    BadMesh(String),
    /// A triangle or definition refers to a vertex that does not exist.
    #[error("{what}: vertex {index} is out of range (the mesh has {count} vertices)")]
    IndexOutOfRange {
        /// Which item holds the index.
        what: String,
        /// The index.
        index: u32,
        /// Number of vertices.
        count: usize,
    },
    /// Two features or parts share a name.
    #[error("the name {} is defined twice", quoted(.0))]
    DuplicateName(String),
    /// A part refers to a feature that is not defined.
    #[error("part {}: unknown feature {}", quoted(part), quoted(feature))]
    UnknownFeature {
        /// The part.
        part: String,
        /// The unknown name.
        feature: String,
    },
    /// A part has fewer than three feature nodes.
    #[error(
        "part {} has {count} feature nodes; a part needs at least three",
        quoted(part)
    )]
    TooFewFeatures {
        /// The part.
        part: String,
        /// How many it has.
        count: usize,
    },
    /// A part lists a feature more than once.
    #[error(
        "part {} lists feature {} more than once",
        quoted(part),
        quoted(feature)
    )]
    FeatureTwiceInPart {
        /// The part.
        part: String,
        /// The feature.
        feature: String,
    },
    /// A feature drives two parts.
    #[error(
        "feature {} belongs to both part {} and part {}",
        quoted(feature),
        quoted(first),
        quoted(second)
    )]
    FeatureInTwoParts {
        /// The feature.
        feature: String,
        /// One part.
        first: String,
        /// The other.
        second: String,
    },
    /// A vertex is listed in two parts.
    #[error(
        "parts {} and {} overlap (both hold vertex {vertex})",
        quoted(first),
        quoted(second)
    )]
    OverlappingParts {
        /// One part.
        first: String,
        /// The other.
        second: String,
        /// A vertex they share.
        vertex: u32,
    },
    /// A feature on one side has no counterpart named on the other.
    #[error(
        "feature {} is on one side of the face but {} is not defined on the other",
        quoted(.0),
        quoted(.1)
    )]
    MissingMirror(String, String),
    /// Fewer than three feature nodes: nothing could place the head.
    #[error("the model defines {0} feature nodes; placing the head needs at least three")]
    TooFewNodes(usize),
    /// The shape modes could not be read.
    #[error("shape modes: {0}")]
    Modes(#[from] crate::modes::ModesError),
    /// The shape modes are for another mesh.
    #[error("the shape modes hold {modes} vertices but the mesh has {mesh}")]
    ModesMismatch {
        /// Vertices in the modes.
        modes: usize,
        /// Vertices in the mesh.
        mesh: usize,
    },
    /// The border interpolation system could not be solved.
    #[error("border interpolation: {0}")]
    Border(String),
}

/// A generic head model, validated, with everything that depends on the
/// model alone precomputed (border interpolation weights, symmetry plane).
#[derive(Clone, Debug)]
pub struct Model {
    /// The mesh.
    pub mesh: Mesh,
    /// Feature nodes.
    pub features: Vec<Feature>,
    /// Face parts.
    pub parts: Vec<Part>,
    /// For each feature, its counterpart on the other side of the face.
    pub mirror: Vec<Option<usize>>,
    /// For each vertex, the part that owns it, `None` for a border node.
    pub owner: Vec<Option<u32>>,
    /// The model's own plane of symmetry, from its feature nodes.
    pub symmetry_plane: Option<Plane>,
    pub(crate) border: BorderWeights,
    /// Notes from construction (e.g. vertices that stay rigid).
    pub warnings: Vec<String>,
    /// The shape modes of the identity prior, where the model has them.
    pub(crate) modes: Option<Modes>,
    /// Per feature `[xyz][mode]`: the modes at its node, for the prior fit.
    pub(crate) node_modes: Vec<f64>,
    /// Named expression offsets, where the model has them.
    pub(crate) expressions: Option<Expressions>,
}

/// The name of the counterpart of a sided feature: the `r` token of the
/// underscore-separated name swapped for `l` (`eye_r_outer` <-> `eye_l_outer`).
pub fn mirror_name(name: &str, side: Side) -> Option<String> {
    let (from, to) = match side {
        Side::Right => ("r", "l"),
        Side::Left => ("l", "r"),
        Side::Mid => return None,
    };
    let tokens: Vec<&str> = name.split('_').collect();
    tokens.contains(&from).then(|| {
        tokens
            .iter()
            .map(|t| if *t == from { to } else { t })
            .collect::<Vec<_>>()
            .join("_")
    })
}

impl Model {
    /// Validates a definition and precomputes what depends on it.
    pub fn new(
        mesh: Mesh,
        features: Vec<Feature>,
        parts: Vec<PartDef>,
    ) -> Result<Model, ModelError> {
        Model::prepared(mesh, features, parts, None)
    }

    /// [`Model::new`], with the border's weights (as bytes) and warnings
    /// taken from an earlier preparation (`io::prepared`) where they fit
    /// this mesh and these parts, else solved for.
    pub(crate) fn prepared(
        mesh: Mesh,
        features: Vec<Feature>,
        parts: Vec<PartDef>,
        border: Option<(&[u8], Vec<String>)>,
    ) -> Result<Model, ModelError> {
        let n = mesh.positions.len();
        if n > MAX_VERTICES {
            return Err(ModelError::BadMesh(format!(
                "the mesh has {n} vertices; a model may have at most {MAX_VERTICES} (bind a denser mesh to a coarse model: docs/reliability.md)"
            )));
        }
        if n == 0 || mesh.triangles.is_empty() {
            return Err(ModelError::BadMesh(
                "the mesh has no vertices or no triangles".into(),
            ));
        }
        if let Some((v, c)) = mesh.positions.iter().enumerate().find_map(|(v, p)| {
            p.coords
                .iter()
                .find(|c| !(c.abs() <= MAX_COORDINATE))
                .map(|&c| (v, c))
        }) {
            return Err(ModelError::BadMesh(format!(
                "vertex {v} has the coordinate {c:e}; a coordinate must be finite and within +-{MAX_COORDINATE:e}"
            )));
        }
        let check = |what: &dyn Fn() -> String, index: u32| {
            if (index as usize) < n {
                Ok(())
            } else {
                Err(ModelError::IndexOutOfRange {
                    what: what(),
                    index,
                    count: n,
                })
            }
        };
        for (t, tri) in mesh.triangles.iter().enumerate() {
            for &v in tri {
                check(&|| format!("triangle {t}"), v)?;
            }
        }
        if let Some(uv) = &mesh.uvs
            && (uv.triangles.len() != mesh.triangles.len()
                || uv
                    .triangles
                    .iter()
                    .flatten()
                    .any(|&i| i as usize >= uv.texcoords.len()))
        {
            return Err(ModelError::BadMesh(
                "the texture coordinates do not match the triangles".into(),
            ));
        }
        let mut by_name = BTreeMap::new();
        for (i, f) in features.iter().enumerate() {
            check(&|| format!("feature '{}'", f.name), f.vertex)?;
            if by_name.insert(f.name.clone(), i).is_some() {
                return Err(ModelError::DuplicateName(f.name.clone()));
            }
        }
        let mut mirror = vec![None; features.len()];
        for (i, f) in features.iter().enumerate() {
            if let Some(m) = mirror_name(&f.name, f.side) {
                match by_name.get(&m) {
                    Some(&j) => mirror[i] = Some(j),
                    None => return Err(ModelError::MissingMirror(f.name.clone(), m)),
                }
            }
        }
        let mut owner: Vec<Option<u32>> = vec![None; n];
        let mut feature_part: Vec<Option<usize>> = vec![None; features.len()];
        let mut part_names = BTreeSet::new();
        let mut validated = Vec::with_capacity(parts.len());
        for (k, part) in parts.into_iter().enumerate() {
            if !part_names.insert(part.name.clone()) {
                return Err(ModelError::DuplicateName(part.name));
            }
            let mut ids = Vec::new();
            for name in &part.features {
                let &i = by_name
                    .get(name)
                    .ok_or_else(|| ModelError::UnknownFeature {
                        part: part.name.clone(),
                        feature: name.clone(),
                    })?;
                if feature_part[i] == Some(k) {
                    return Err(ModelError::FeatureTwiceInPart {
                        part: part.name,
                        feature: name.clone(),
                    });
                }
                if let Some(other) = feature_part[i] {
                    let first: &Part = &validated[other];
                    return Err(ModelError::FeatureInTwoParts {
                        feature: name.clone(),
                        first: first.name.clone(),
                        second: part.name.clone(),
                    });
                }
                feature_part[i] = Some(k);
                ids.push(i);
            }
            if ids.len() < 3 {
                return Err(ModelError::TooFewFeatures {
                    part: part.name,
                    count: ids.len(),
                });
            }
            for &v in &part.vertices {
                check(&|| format!("part '{}'", part.name), v)?;
                if let Some(o) = owner[v as usize] {
                    let first = if o as usize == k {
                        part.name.clone()
                    } else {
                        validated[o as usize].name.clone()
                    };
                    return Err(ModelError::OverlappingParts {
                        first,
                        second: part.name,
                        vertex: v,
                    });
                }
                owner[v as usize] = Some(k as u32);
            }
            validated.push(Part {
                name: part.name,
                features: ids,
                vertices: part.vertices,
            });
        }
        if features.len() < 3 {
            return Err(ModelError::TooFewNodes(features.len()));
        }
        let centres: Vec<Point3<f64>> = features
            .iter()
            .map(|f| mesh.positions[f.vertex as usize])
            .collect();
        let prepared = border.and_then(|(bytes, warnings)| {
            let fingerprint = crate::border::fingerprint(&mesh, &owner, validated.len(), &centres);
            Some((
                BorderWeights::from_bytes(bytes, fingerprint, n, validated.len())?,
                warnings,
            ))
        });
        let (border, warnings) = match prepared {
            Some(prepared) => prepared,
            None => BorderWeights::new(&mesh, &owner, validated.len(), &centres)
                .map_err(ModelError::Border)?,
        };
        let symmetry_plane = {
            let pos = |i: usize| mesh.positions[features[i].vertex as usize];
            let midline: Vec<_> = (0..features.len())
                .filter(|&i| features[i].side == Side::Mid)
                .map(pos)
                .collect();
            let pairs: Vec<_> = (0..features.len())
                .filter(|&i| features[i].side == Side::Right)
                .filter_map(|i| mirror[i].map(|j| (pos(i), pos(j))))
                .collect();
            model_plane(&midline, &pairs)
        };
        Ok(Model {
            mesh,
            features,
            parts: validated,
            mirror,
            owner,
            symmetry_plane,
            border,
            warnings,
            modes: None,
            node_modes: Vec::new(),
            expressions: None,
        })
    }

    /// The model with shape modes for the identity prior (see [`crate::prior`]).
    pub fn with_modes(mut self, modes: Modes) -> Result<Model, ModelError> {
        if modes.vertices() != self.mesh.positions.len() {
            return Err(ModelError::ModesMismatch {
                modes: modes.vertices(),
                mesh: self.mesh.positions.len(),
            });
        }
        let mut node_modes = Vec::with_capacity(self.features.len() * 3 * modes.count());
        for f in &self.features {
            for a in 0..3 {
                for k in 0..modes.count() {
                    node_modes.push(modes.offset(k, f.vertex as usize)[a]);
                }
            }
        }
        self.node_modes = node_modes;
        self.modes = Some(modes);
        Ok(self)
    }

    /// The shape modes of the identity prior, where the model has them.
    pub fn modes(&self) -> Option<&Modes> {
        self.modes.as_ref()
    }

    /// The modes at the nodes of features `ids`, the first `m` of each:
    /// `[point][xyz][mode]`, as [`crate::prior::PriorData`] takes them.
    pub(crate) fn node_blocks(&self, ids: &[usize], m: usize) -> Vec<f64> {
        let all = self.modes.as_ref().map_or(0, |x| x.count());
        let m = m.min(all);
        ids.iter()
            .flat_map(|&i| (0..3).map(move |a| (i, a)))
            .flat_map(|(i, a)| {
                let at = (3 * i + a) * all;
                self.node_modes[at..at + m].iter().copied()
            })
            .collect()
    }

    /// The modes at `vertices`, the first `m` of each, as
    /// [`Model::node_blocks`] gives them for features.
    pub(crate) fn vertex_blocks(&self, vertices: &[u32], m: usize) -> Vec<f64> {
        let Some(modes) = &self.modes else {
            return Vec::new();
        };
        let m = m.min(modes.count());
        let offsets = |v: u32| (0..m).map(move |k| modes.offset(k, v as usize));
        vertices
            .iter()
            .flat_map(|&v| (0..3).flat_map(move |a| offsets(v).map(move |o| o[a])))
            .collect()
    }

    /// The model with expressions (see [`crate::expressions`]).
    pub fn with_expressions(mut self, expressions: Expressions) -> Result<Model, ModelError> {
        if expressions.offsets().vertices() != self.mesh.positions.len() {
            return Err(ModelError::ModesMismatch {
                modes: expressions.offsets().vertices(),
                mesh: self.mesh.positions.len(),
            });
        }
        self.expressions = Some(expressions);
        Ok(self)
    }

    /// The model's expressions, where it has them.
    pub fn expressions(&self) -> Option<&Expressions> {
        self.expressions.as_ref()
    }

    /// The model without its shape modes (the pipeline as without a prior).
    pub fn without_modes(mut self) -> Model {
        self.modes = None;
        self.node_modes.clear();
        self
    }

    /// The head's size: the RMS distance of the feature nodes from their
    /// centre, model units.
    pub fn size(&self) -> f64 {
        let nodes: Vec<_> = (0..self.features.len()).map(|i| self.node(i)).collect();
        rms_radius(&nodes)
    }

    /// Index of the feature called `name`.
    pub fn feature_index(&self, name: &str) -> Option<usize> {
        self.features.iter().position(|f| f.name == name)
    }

    /// Position of a feature node in the model frame.
    pub fn node(&self, feature: usize) -> Point3<f64> {
        self.mesh.positions[self.features[feature].vertex as usize]
    }

    /// Centroid of part `k`'s feature nodes (model frame).
    pub fn part_centre(&self, k: usize) -> Point3<f64> {
        let part = &self.parts[k];
        let sum: nalgebra::Vector3<f64> = part.features.iter().map(|&i| self.node(i).coords).sum();
        Point3::from(sum / part.features.len().max(1) as f64)
    }

    /// Number of border (interpolated) vertices.
    pub fn border_count(&self) -> usize {
        self.owner.iter().filter(|o| o.is_none()).count()
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A small grid mesh (`w` x `h` vertices) in the z = 0 plane.
    pub(crate) fn grid(w: u32, h: u32) -> Mesh {
        let positions = (0..h)
            .flat_map(|y| (0..w).map(move |x| Point3::new(x as f64, y as f64, 0.0)))
            .collect();
        let mut triangles = Vec::new();
        for y in 0..h - 1 {
            for x in 0..w - 1 {
                let i = y * w + x;
                triangles.push([i, i + 1, i + w + 1]);
                triangles.push([i, i + w + 1, i + w]);
            }
        }
        Mesh {
            positions,
            triangles,
            uvs: None,
        }
    }

    fn feat(name: &str, vertex: u32) -> Feature {
        Feature {
            name: name.into(),
            vertex,
            side: Side::Mid,
            seen_in: SeenIn::default(),
        }
    }

    #[test]
    fn mirror_names() {
        assert_eq!(
            mirror_name("eye_r_outer", Side::Right).as_deref(),
            Some("eye_l_outer")
        );
        assert_eq!(
            mirror_name("mouth_l", Side::Left).as_deref(),
            Some("mouth_r")
        );
        assert_eq!(mirror_name("nose_tip", Side::Mid), None);
    }

    #[test]
    fn validation_errors_are_specific() {
        let mesh = grid(5, 5);
        let f = vec![feat("a", 0), feat("b", 1), feat("c", 5), feat("d", 24)];
        let part = |name: &str, fs: &[&str], vs: Vec<u32>| PartDef {
            name: name.into(),
            features: fs.iter().map(|s| s.to_string()).collect(),
            vertices: vs,
        };
        let ok = Model::new(
            mesh.clone(),
            f.clone(),
            vec![part("p", &["a", "b", "c"], vec![0, 1, 5, 6])],
        )
        .unwrap();
        assert_eq!(ok.border_count(), 21);
        let err = |parts, features| Model::new(mesh.clone(), features, parts).unwrap_err();
        assert!(matches!(
            err(vec![part("p", &["a", "b", "x"], vec![])], f.clone()),
            ModelError::UnknownFeature { .. }
        ));
        assert!(matches!(
            err(vec![part("p", &["a", "b"], vec![0])], f.clone()),
            ModelError::TooFewFeatures { count: 2, .. }
        ));
        assert!(matches!(
            err(vec![part("p", &["a", "b", "c"], vec![99])], f.clone()),
            ModelError::IndexOutOfRange { index: 99, .. }
        ));
        let overlap = vec![
            part("p", &["a", "b", "c"], vec![0, 1]),
            part("q", &["d", "a", "b"], vec![1, 2]),
        ];
        assert!(matches!(
            err(overlap, f.clone()),
            ModelError::FeatureInTwoParts { .. }
        ));
        let f5 = vec![
            feat("a", 0),
            feat("b", 1),
            feat("c", 5),
            feat("d", 24),
            feat("e", 23),
            feat("g", 22),
        ];
        let overlap = vec![
            part("p", &["a", "b", "c"], vec![0, 1]),
            part("q", &["d", "e", "g"], vec![1, 2]),
        ];
        assert!(matches!(
            err(overlap, f5),
            ModelError::OverlappingParts { vertex: 1, .. }
        ));
        assert!(matches!(
            err(vec![], vec![feat("a", 0), feat("a", 1)]),
            ModelError::DuplicateName(_)
        ));
        assert!(matches!(
            err(vec![], vec![feat("a", 40)]),
            ModelError::IndexOutOfRange { .. }
        ));
        let sided = vec![Feature {
            name: "eye_r".into(),
            vertex: 0,
            side: Side::Right,
            seen_in: SeenIn::default(),
        }];
        assert!(matches!(err(vec![], sided), ModelError::MissingMirror(..)));
        // A feature listed three times in one part (this panicked).
        assert!(matches!(
            err(vec![part("p", &["a", "a", "a"], vec![0])], f.clone()),
            ModelError::FeatureTwiceInPart { .. }
        ));
        // Too large, or too far out, to be a head.
        let mut huge = mesh.clone();
        huge.positions.resize(MAX_VERTICES + 1, Point3::origin());
        let e = Model::new(huge, f.clone(), vec![]).unwrap_err().to_string();
        assert!(e.contains("a model may have at most 1500000"), "{e}");
        let mut far = mesh.clone();
        far.positions[3].y = 1e300;
        let e = Model::new(far, f, vec![]).unwrap_err().to_string();
        assert!(e.contains("vertex 3 has the coordinate 1e300"), "{e}");
    }
}
