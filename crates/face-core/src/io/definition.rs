//! The model definition file, format `face-model/1` (TOML): the mesh, the
//! feature nodes by vertex index and the face parts. See `docs/formats.md`.
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::IoError;
use super::read::{DATA_LIMIT, TEXT_LIMIT, read_bytes, read_text};
use super::views::Units;
use super::{key, quoted, vocabulary};
use crate::expressions::Expressions;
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
    /// The modes file, if the definition names one.
    pub modes_path: Option<PathBuf>,
    /// The expressions file, if the definition names one.
    pub expressions_path: Option<PathBuf>,
}

impl LoadedModel {
    /// Whether this is the shipped head ([`super::output::shipped_head`]),
    /// whose vertices automatic landmarks are tied to.
    pub fn is_shipped_head(&self) -> bool {
        self.mesh_path.starts_with(super::output::SHIPPED)
    }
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
    expressions: Option<RawExpressions>,
    axes: Option<RawAxes>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawExpressions {
    file: String,
    names: Vec<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawAxes {
    up: String,
    forward: String,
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
    if let Some("obj" | "glb" | "gltf") = super::output::extension(path).as_deref() {
        return Err(IoError::parse(
            path,
            0,
            "is a mesh: a model is a face-model/1 definition (TOML) that names its mesh, its features and parts (docs/formats.md)",
        ));
    }
    let read = |p: &Path| read_bytes(p, DATA_LIMIT);
    parse_model(&read_text(path, TEXT_LIMIT)?, path, &read_mesh, &read)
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
    parse_prepared_model(text, path, load_mesh, load_bytes, None)
}

/// [`parse_model`], with the border weights (as bytes) and warnings of
/// an earlier preparation where they fit (`io::prepared`).
pub(crate) fn parse_prepared_model(
    text: &str,
    path: &Path,
    load_mesh: &dyn Fn(&Path) -> Result<Mesh, IoError>,
    load_bytes: &dyn Fn(&Path) -> Result<Vec<u8>, IoError>,
    border: Option<(&[u8], Vec<String>)>,
) -> Result<LoadedModel, IoError> {
    let raw: Raw = toml::from_str(text).map_err(|e| toml_error(text, path, &e))?;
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
    let mut mesh = load_mesh(&mesh_path)?;
    if let Some(a) = &raw.axes {
        if (raw.modes.is_some() || raw.expressions.is_some()) && (a.up != "+y" || a.forward != "+z")
        {
            return Err(bad(
                "axes",
                "shape modes and expressions need the mesh in the model frame (+y up, +z forward); turn the mesh and its offsets first".into(),
            ));
        }
        let r = super::axes::rotation(&a.up, &a.forward).map_err(|m| bad("axes", m))?;
        for p in &mut mesh.positions {
            *p = nalgebra::Point3::from(r * p.coords);
        }
    }
    let count = mesh.positions.len();
    // Indices are checked before anything is made of them (a range of
    // four billion would otherwise be expanded first).
    let index = |field: &str, v: u32| -> Result<u32, IoError> {
        match v as usize {
            v if v < count => Ok(v as u32),
            v if v == count => Err(bad(
                field,
                format!(
                    "vertex {v} is one past the last of the mesh's {count}: indices are 0-based (are these 1-based?)"
                ),
            )),
            v => Err(bad(
                field,
                format!("vertex {v} is out of range (the mesh has {count} vertices)"),
            )),
        }
    };
    let mut features = Vec::new();
    for (name, f) in &raw.features {
        let Some(known) = vocabulary::entry(name) else {
            let hint = match vocabulary::nearest(name) {
                Some(n) => format!("; did you mean '{n}'?"),
                None => String::new(),
            };
            return Err(bad(
                &format!("features.{}", key(name)),
                format!("not a feature of the vocabulary (assets/vocabulary.toml){hint}"),
            ));
        };
        // A vocabulary name: safe to show as it is.
        let field = |key: &str| format!("features.{name}.{key}");
        let side = match f.side.as_str() {
            "mid" => Side::Mid,
            "r" | "right" => Side::Right,
            "l" | "left" => Side::Left,
            s => {
                return Err(bad(
                    &field("side"),
                    format!("expected \"mid\", \"r\" or \"l\", got {}", quoted(s)),
                ));
            }
        };
        if f.side.get(..1) != known.side.get(..1) {
            return Err(bad(
                &field("side"),
                format!(
                    "is {}, but {name} is on side \"{}\"",
                    quoted(&f.side),
                    known.side
                ),
            ));
        }
        index(&field("vertex"), f.vertex)?;
        let seen_in = match &f.seen_in {
            None => SeenIn::default(),
            Some(views) => {
                if let Some(v) = views
                    .iter()
                    .find(|v| !["front", "profile"].contains(&v.as_str()))
                {
                    return Err(bad(
                        &field("seen_in"),
                        format!("expected \"front\" and/or \"profile\", got {}", quoted(v)),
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
    super::axes::check(&features, &mesh.positions).map_err(|m| {
        let field = if raw.axes.is_some() {
            "axes"
        } else {
            "features"
        };
        bad(field, m)
    })?;
    let mut parts: Vec<PartDef> = Vec::new();
    let mut specs = Vec::new();
    for (k, p) in raw.parts.iter().enumerate() {
        match &p.vertices {
            Some(list) => {
                let field = format!("parts[{k}] {}.vertices", quoted(&p.name));
                let mut vertices = Vec::new();
                for item in list {
                    match *item {
                        Index::One(v) => vertices.push(index(&field, v)?),
                        Index::Range([a, b]) if a <= b => {
                            index(&field, b)?;
                            vertices.extend(a..=b);
                        }
                        Index::Range([a, b]) => {
                            return Err(bad(&field, format!("range [{a}, {b}] runs backwards")));
                        }
                    }
                    if vertices.len() > count {
                        return Err(bad(
                            &field,
                            format!(
                                "lists more vertices than the mesh's {count}: parts must not overlap"
                            ),
                        ));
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
                crate::layout::DEFAULT_LAYOUT_IN_CM.scaled(1.0 / units.metres() / 100.0)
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
    let mut model = Model::prepared(mesh, features, parts, border)
        .map_err(|e| IoError::parse(path, 0, e.to_string()))?;
    if let Some(w) = size_warning(&model, units) {
        model.warnings.push(w);
    }
    let modes_path = raw
        .modes
        .as_ref()
        .map(|file| path.parent().unwrap_or(Path::new(".")).join(file));
    if let Some(modes_path) = &modes_path {
        let modes = Modes::from_bytes(&load_bytes(modes_path)?, model.mesh.positions.len())
            .map_err(|e| IoError::parse(modes_path, 0, format!("modes: {e}")))?;
        model = model
            .with_modes(modes)
            .map_err(|e| IoError::parse(path, 0, format!("modes: {e}")))?;
    }
    let mut expressions_path = None;
    if let Some(e) = raw.expressions {
        let file = path.parent().unwrap_or(Path::new(".")).join(&e.file);
        expressions_path = Some(file.clone());
        let offsets = Modes::from_bytes(&load_bytes(&file)?, model.mesh.positions.len())
            .map_err(|e| IoError::parse(&file, 0, format!("expressions: {e}")))?;
        let expressions = Expressions::new(e.names, offsets)
            .map_err(|e| bad("expressions.names", e.to_string()))?;
        model = model
            .with_expressions(expressions)
            .map_err(|e| bad("expressions", e.to_string()))?;
    }
    Ok(LoadedModel {
        model,
        units,
        mesh_path,
        modes_path,
        expressions_path,
    })
}

/// A warning where the outer eye corners are ten times closer or farther
/// than a person's (about 9 cm): the mesh is probably in another unit.
fn size_warning(model: &Model, units: Units) -> Option<String> {
    let node = |n: &str| model.feature_index(n).map(|i| model.node(i));
    let metres = (node("eye_r_outer")? - node("eye_l_outer")?).norm() * units.metres();
    let ratio = metres / 0.09;
    if (0.1..=10.0).contains(&ratio) {
        return None;
    }
    let guess = [Units::Mm, Units::Cm, Units::M]
        .into_iter()
        .min_by(|a, b| {
            let off = |u: Units| (metres / units.metres() * u.metres() / 0.09).ln().abs();
            off(*a).total_cmp(&off(*b))
        })
        .unwrap_or(units);
    Some(format!(
        "the outer eye corners are {:.3} {} apart, {ratio:.3} times a person's 9 cm: is the mesh in {} (units = \"{}\")?",
        metres / units.metres(),
        units.name(),
        guess.name(),
        guess.name()
    ))
}

/// A TOML error with its line, and the key where the crate's message lacks
/// it (a duplicate key).
fn toml_error(text: &str, path: &Path, e: &toml::de::Error) -> IoError {
    let span = e
        .span()
        .map(|s| s.start.min(text.len())..s.end.min(text.len()));
    let line = span.as_ref().map_or(0, |s| {
        text.as_bytes()[..s.start]
            .iter()
            .filter(|&&b| b == b'\n')
            .count()
            + 1
    });
    let mut message = e.message().trim_end().to_string();
    if let Some(s) = span.filter(|s| {
        message.starts_with("duplicate key")
            && text.is_char_boundary(s.start)
            && text.is_char_boundary(s.end)
    }) {
        message = format!("{message} {}", quoted(text[s].trim()));
    }
    IoError::parse(path, line, message)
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
        Some("glb" | "gltf") => super::gltf_mesh::read_gltf(path),
        _ => Err(IoError::parse(
            path,
            0,
            "unknown mesh format: expected .obj, .glb or .gltf",
        )),
    }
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
    fn a_definition_names_its_expressions() {
        let offsets = Modes::from_mode_major(2, 4, &[0.25; 24])
            .unwrap()
            .to_bytes();
        let file = |p: &Path| match p.file_name().and_then(|n| n.to_str()) {
            Some("e.modes") => Ok(offsets.clone()),
            _ => no_file(p),
        };
        let load = |file_name: &str, names: &str| {
            let text = format!(
                "format = \"face-model/1\"\nmesh = \"tetra.obj\"\n[expressions]\nfile = \"{file_name}\"\nnames = [{names}]\n[features]\nchin = {{ vertex = 0, side = \"mid\" }}\nnose_tip = {{ vertex = 1, side = \"mid\" }}\nnasion = {{ vertex = 2, side = \"mid\" }}\n"
            );
            parse_model(&text, Path::new("m.toml"), &tetra, &file).map(|l| l.model)
        };
        let model = load("e.modes", "\"smile\", \"blink\"").unwrap();
        assert_eq!(model.expressions().unwrap().names(), ["smile", "blink"]);
        let e = load("e.modes", "\"smile\"").unwrap_err().to_string();
        assert!(
            e.starts_with("m.toml: expressions.names: 1 names for 2 expressions"),
            "{e}"
        );
        let e = load("e.modes", "\"smile\", \"smile\"")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("expressions.names: expression name 'smile' is empty or given twice"),
            "{e}"
        );
        let e = load("gone.modes", "\"a\"").unwrap_err().to_string();
        assert!(e.contains("gone.modes"), "{e}");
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
        // Indices against the mesh, before a range is expanded.
        check(
            &format!("{head}[features]\nchin = {{ vertex = 4, side = \"mid\" }}\n"),
            "features.chin.vertex: vertex 4 is one past the last of the mesh's 4: indices are 0-based",
        );
        check(
            &format!(
                "{head}[[parts]]\nname = \"p\"\nfeatures = [\"a\"]\nvertices = [[0, 4294967295]]\n"
            ),
            "parts[0] 'p'.vertices: vertex 4294967295 is out of range (the mesh has 4 vertices)",
        );
        check(
            &format!(
                "{head}[[parts]]\nname = \"p\"\nfeatures = [\"a\"]\nvertices = [[0, 3], [0, 3]]\n"
            ),
            "lists more vertices than the mesh's 4",
        );
        // Names against the vocabulary, sides against the names.
        check(
            &format!("{head}[features]\nnose_tipp = {{ vertex = 0, side = \"mid\" }}\n"),
            "features.nose_tipp: not a feature of the vocabulary (assets/vocabulary.toml); did you mean 'nose_tip'?",
        );
        check(
            &format!("{head}[features]\neye_r_outer = {{ vertex = 0, side = \"l\" }}\n"),
            "features.eye_r_outer.side: is 'l', but eye_r_outer is on side \"r\"",
        );
        // A duplicate key is named, on its own line.
        check(
            &format!(
                "{head}[features]\nchin = {{ vertex = 0, side = \"mid\" }}\nchin = {{ vertex = 1, side = \"mid\" }}\n"
            ),
            ":5: duplicate key 'chin'",
        );
        // Escape codes and long names do not reach the terminal whole.
        let long = format!("\\u001b[31m{}", "x".repeat(10_000));
        let e = parse_model(
            &format!("{head}[features]\n\"{long}\" = {{ vertex = 0, side = \"mid\" }}\n"),
            Path::new("m.toml"),
            &tetra,
            &no_file,
        )
        .unwrap_err()
        .to_string();
        assert!(!e.contains('\u{1b}') && e.len() < 300, "{e}");
        assert!(
            e.contains("\\u{1b}[31mxxx") && e.contains("more characters"),
            "{e}"
        );
    }
}
