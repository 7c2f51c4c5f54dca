//! The model definition file, format `face-model/1` (TOML): the mesh, the
//! feature nodes by vertex index and the face parts. See `docs/formats.md`.
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::views::Units;
use super::{IoError, read_to_string};
use crate::layout::{Layout, PartSpec, layout_parts};
use crate::model::{Feature, Mesh, Model, PartDef, SeenIn, Side};
use crate::modes::Modes;

/// A model loaded from its definition.
#[derive(Clone, Debug)]
pub struct LoadedModel {
    /// The validated model.
    pub model: Model,
    /// The unit of the mesh coordinates.
    pub units: Units,
    /// The mesh file.
    pub mesh_path: PathBuf,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Raw {
    format: String,
    mesh: String,
    units: Option<String>,
    #[serde(default)]
    features: BTreeMap<String, RawFeature>,
    #[serde(default)]
    parts: Vec<RawPart>,
    layout: Option<RawLayout>,
    modes: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFeature {
    vertex: u32,
    side: String,
    seen_in: Option<Vec<String>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPart {
    name: String,
    features: Vec<String>,
    vertices: Option<Vec<Index>>,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum Index {
    One(u32),
    Range([u32; 2]),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLayout {
    kind: String,
    radius: Option<f64>,
}

/// Reads a definition, the mesh it names (OBJ, or glTF/GLB: the first
/// mesh's first primitive) and its shape modes if it names them, and
/// validates the model.
pub fn read_model(path: &Path) -> Result<LoadedModel, IoError> {
    let read = |p: &Path| {
        std::fs::read(p).map_err(|source| IoError::File {
            path: p.to_path_buf(),
            source,
        })
    };
    parse_model(&read_to_string(path)?, path, &read_mesh, &read)
}

/// Parses definition text; `path` names it in errors and anchors the paths
/// of the mesh, which `load_mesh` reads, and of the modes file, whose bytes
/// `load_bytes` reads (so that a program can embed all three).
pub fn parse_model(
    text: &str,
    path: &Path,
    load_mesh: &dyn Fn(&Path) -> Result<Mesh, IoError>,
    load_bytes: &dyn Fn(&Path) -> Result<Vec<u8>, IoError>,
) -> Result<LoadedModel, IoError> {
    let raw: Raw = toml::from_str(text).map_err(|e| {
        let line = e.span().map_or(0, |s| {
            text[..s.start.min(text.len())].lines().count().max(1)
        });
        IoError::parse(path, line, e.message().to_string())
    })?;
    let bad = |field: &str, msg: String| IoError::parse(path, 0, format!("{field}: {msg}"));
    if raw.format != "face-model/1" {
        return Err(bad(
            "format",
            format!("expected \"face-model/1\", got \"{}\"", raw.format),
        ));
    }
    let units = match raw.units.as_deref() {
        None => Units::Cm,
        Some(u) => Units::parse(u).ok_or_else(|| {
            bad(
                "units",
                format!("expected \"mm\", \"cm\" or \"m\", got \"{u}\""),
            )
        })?,
    };
    let mesh_path = path.parent().unwrap_or(Path::new(".")).join(&raw.mesh);
    let mesh = load_mesh(&mesh_path)?;
    let mut features = Vec::new();
    for (name, f) in &raw.features {
        let side = match f.side.as_str() {
            "mid" => Side::Mid,
            "r" | "right" => Side::Right,
            "l" | "left" => Side::Left,
            s => {
                return Err(bad(
                    &format!("features.{name}.side"),
                    format!("expected \"mid\", \"r\" or \"l\", got \"{s}\""),
                ));
            }
        };
        let seen_in = match &f.seen_in {
            None => SeenIn::default(),
            Some(views) => {
                if let Some(v) = views
                    .iter()
                    .find(|v| !["front", "profile"].contains(&v.as_str()))
                {
                    return Err(bad(
                        &format!("features.{name}.seen_in"),
                        format!("expected \"front\" and/or \"profile\", got \"{v}\""),
                    ));
                }
                SeenIn {
                    front: views.iter().any(|v| v == "front"),
                    profile: views.iter().any(|v| v == "profile"),
                }
            }
        };
        features.push(Feature {
            name: name.clone(),
            vertex: f.vertex,
            side,
            seen_in,
        });
    }
    let mut parts: Vec<PartDef> = Vec::new();
    let mut specs = Vec::new();
    for (k, p) in raw.parts.iter().enumerate() {
        match &p.vertices {
            Some(list) => {
                let mut vertices = Vec::new();
                for item in list {
                    match *item {
                        Index::One(v) => vertices.push(v),
                        Index::Range([a, b]) if a <= b => vertices.extend(a..=b),
                        Index::Range([a, b]) => {
                            return Err(bad(
                                &format!("parts[{k}] '{}'.vertices", p.name),
                                format!("range [{a}, {b}] runs backwards"),
                            ));
                        }
                    }
                }
                parts.push(PartDef {
                    name: p.name.clone(),
                    features: p.features.clone(),
                    vertices,
                });
            }
            None => specs.push(PartSpec {
                name: p.name.clone(),
                features: p.features.clone(),
            }),
        }
    }
    if !specs.is_empty() {
        let layout = match raw.layout.as_ref().map(|l| (l.kind.as_str(), l.radius)) {
            Some(("paper", _)) => Layout::Paper,
            Some(("local", Some(r))) if r > 0.0 && r.is_finite() => Layout::Local { radius: r },
            None | Some(("local", None)) => {
                crate::synthetic::DEFAULT_LAYOUT_IN_CM.scaled(1.0 / units.metres() / 100.0)
            }
            Some((kind, _)) => {
                return Err(bad(
                    "layout",
                    format!(
                        "kind \"{kind}\" with that radius is not \"paper\" or \"local\" with a positive radius"
                    ),
                ));
            }
        };
        parts.extend(layout_parts(&mesh, &features, &specs, layout));
    }
    let mut model =
        Model::new(mesh, features, parts).map_err(|e| IoError::parse(path, 0, e.to_string()))?;
    if let Some(file) = &raw.modes {
        let modes_path = path.parent().unwrap_or(Path::new(".")).join(file);
        let modes = Modes::from_bytes(&load_bytes(&modes_path)?, model.mesh.positions.len())
            .map_err(|e| IoError::parse(&modes_path, 0, format!("modes: {e}")))?;
        model = model
            .with_modes(modes)
            .map_err(|e| IoError::parse(path, 0, format!("modes: {e}")))?;
    }
    Ok(LoadedModel {
        model,
        units,
        mesh_path,
    })
}

/// Reads a mesh by its extension: `.obj`, `.glb` or `.gltf`.
pub fn read_mesh(path: &Path) -> Result<Mesh, IoError> {
    match path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("obj") => super::obj::read_obj(path),
        Some("glb" | "gltf") => read_gltf(path),
        _ => Err(IoError::parse(
            path,
            0,
            "unknown mesh format: expected .obj, .glb or .gltf",
        )),
    }
}

fn read_gltf(path: &Path) -> Result<Mesh, IoError> {
    let (doc, buffers, _) = gltf::import(path)
        .map_err(|e| IoError::parse(path, 0, format!("not a readable glTF file: {e}")))?;
    let prim = doc
        .meshes()
        .next()
        .and_then(|m| m.primitives().next())
        .ok_or_else(|| IoError::parse(path, 0, "the file holds no mesh"))?;
    let reader = prim.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
    let positions: Vec<_> = reader
        .read_positions()
        .ok_or_else(|| IoError::parse(path, 0, "the mesh has no POSITION attribute"))?
        .map(|p| nalgebra::Point3::new(p[0] as f64, p[1] as f64, p[2] as f64))
        .collect();
    let indices: Vec<u32> = match reader.read_indices() {
        Some(i) => i.into_u32().collect(),
        None => (0..positions.len() as u32).collect(),
    };
    if !indices.len().is_multiple_of(3) || indices.iter().any(|&i| i as usize >= positions.len()) {
        return Err(IoError::parse(
            path,
            0,
            "the indices do not form triangles over the vertices",
        ));
    }
    let triangles: Vec<[u32; 3]> = indices
        .chunks_exact(3)
        .map(|c| [c[0], c[1], c[2]])
        .collect();
    let uvs = reader.read_tex_coords(0).map(|t| {
        let texcoords: Vec<[f32; 2]> = t.into_f32().map(|[u, v]| [u, 1.0 - v]).collect();
        crate::model::MeshUvs {
            texcoords,
            triangles: triangles.clone(),
        }
    });
    if positions.is_empty() || triangles.is_empty() {
        return Err(IoError::parse(
            path,
            0,
            "no vertices or no faces: not a mesh",
        ));
    }
    Ok(Mesh {
        positions,
        triangles,
        uvs,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const TETRA: &str = "v 0 0 0\nv 4 0 0\nv 0 5 0\nv 0 0 3\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";

    fn no_file(p: &Path) -> Result<Vec<u8>, IoError> {
        Err(IoError::parse(p, 0, "no such file in this test"))
    }

    fn tetra(_: &Path) -> Result<Mesh, IoError> {
        super::super::obj::parse_obj(TETRA, Path::new("tetra.obj"))
    }

    #[test]
    fn the_documented_example_loads() {
        let doc = include_str!("../../../../docs/formats.md");
        let start = doc.find("```toml\n").expect("a toml block") + 8;
        let end = start + doc[start..].find("```").expect("its end");
        let loaded = parse_model(
            &doc[start..end],
            Path::new("docs/model.toml"),
            &tetra,
            &no_file,
        )
        .unwrap();
        assert_eq!(loaded.model.features.len(), 4);
        assert_eq!(loaded.model.parts[0].features.len(), 3);
        assert!(!loaded.model.parts[0].vertices.is_empty());
        assert_eq!(loaded.mesh_path, Path::new("docs/tetra.obj"));
    }

    #[test]
    fn errors_name_the_file_and_key() {
        let check = |text: &str, want: &str| {
            let e = parse_model(text, Path::new("m.toml"), &tetra, &no_file)
                .unwrap_err()
                .to_string();
            assert!(
                e.starts_with("m.toml:") && e.contains(want),
                "{e} (wanted {want})"
            );
        };
        let head = "format = \"face-model/1\"\nmesh = \"tetra.obj\"\n";
        check("format = \"face-model/2\"\nmesh = \"x.obj\"\n", "format");
        check(
            &format!("{head}[features]\nchin = {{ vertex = 0, side = \"top\" }}\n"),
            "features.chin.side",
        );
        check(
            &format!("{head}[features]\nchin = {{ vertex = 0, sidee = \"mid\" }}\n"),
            "sidee",
        );
        check(
            &format!(
                "{head}[features]\nchin = {{ vertex = 0, side = \"mid\", seen_in = [\"back\"] }}\n"
            ),
            "features.chin.seen_in",
        );
        check(
            &format!("{head}[[parts]]\nname = \"p\"\nfeatures = [\"a\"]\nvertices = [[3, 1]]\n"),
            "runs backwards",
        );
        check(&format!("{head}units = \"inch\"\n"), "units");
    }
}
