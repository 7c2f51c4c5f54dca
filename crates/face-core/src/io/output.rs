//! What an adaptation writes: the mesh (GLB in metres, or OBJ + MTL in the
//! views' units) in the model or the rig frame, and the shipped head it
//! starts from. `face-cli` and the app share this, so the same input gives
//! the same bytes.
use std::path::{Path, PathBuf};

use nalgebra::{Matrix3, Point3};

use super::IoError;
use super::definition::{LoadedModel, parse_model, parse_prepared_model};
use super::export::{Embedded, Morphs, glb_bytes_textured, obj_text_textured};
use super::views::Units;
use super::write::write_all_atomic;
use crate::adapt::Adaptation;
use crate::expressions::{Carried, Transfer};
use crate::model::Mesh;
use crate::texture::Encoded;

use faceadapt_assets::{HEAD_EXPRESSIONS, HEAD_MODES, HEAD_OBJ, HEAD_PREPARED, HEAD_TOML};

/// Where the shipped head's files are said to be (they are embedded).
pub(crate) const SHIPPED: &str = "<shipped head>";

/// The generic head shipped with faceadapt (ICT-FaceKit, `assets/ict-head`),
/// with its identity modes: its mesh and border weights as prepared in
/// `head.prepared` (what [`shipped_head_unprepared`] makes from its OBJ).
pub fn shipped_head() -> Result<LoadedModel, IoError> {
    let Some((mesh, border, warnings)) = super::prepared::parse_prepared(HEAD_PREPARED) else {
        return shipped_head_unprepared();
    };
    let mesh = std::cell::Cell::new(Some(mesh));
    parse_prepared_model(
        HEAD_TOML,
        Path::new(SHIPPED).join("head.toml").as_path(),
        &|p| match mesh.take() {
            Some(m) => Ok(m),
            None => super::obj::parse_obj(HEAD_OBJ, p),
        },
        &shipped_bytes,
        Some((border, warnings)),
    )
}

/// The shipped head as [`shipped_head`], but prepared afresh from its OBJ
/// (what `head.prepared` must equal).
pub fn shipped_head_unprepared() -> Result<LoadedModel, IoError> {
    parse_model(
        HEAD_TOML,
        Path::new(SHIPPED).join("head.toml").as_path(),
        &|p| super::obj::parse_obj(HEAD_OBJ, p),
        &shipped_bytes,
    )
}

/// The shipped head's embedded files, by name.
fn shipped_bytes(path: &Path) -> Result<Vec<u8>, IoError> {
    match path.file_name().and_then(|n| n.to_str()) {
        Some("expressions.modes") => Ok(HEAD_EXPRESSIONS.to_vec()),
        _ => Ok(HEAD_MODES.to_vec()),
    }
}

/// The frame of written vertices.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Frame {
    /// The generic model's orientation and origin, at the measured size.
    #[default]
    Model,
    /// The rig frame of eq. (1), where the 3D points live.
    World,
}

/// The mesh extensions [`write_mesh`] knows.
pub const MESH_EXTENSIONS: &[&str] = &["glb", "obj"];

/// `path`'s extension, lower case.
pub fn extension(path: &Path) -> Option<String> {
    path.extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
}

/// The file a texture of an OBJ `out` is written to: beside it, named
/// after it.
pub fn texture_path(out: &Path, texture: &Encoded) -> PathBuf {
    out.with_extension(texture.format.extension())
}

/// What a written head carries besides its shape.
#[derive(Clone, Copy, Debug, Default)]
pub struct Attached<'a> {
    /// The texture from the photos.
    pub texture: Option<&'a Encoded>,
    /// The expressions, carried onto the adaptation's model frame (rig
    /// units): [`expressions_of`]. A GLB has them as morph targets; an OBJ
    /// cannot.
    pub expressions: Option<&'a Carried>,
}

/// The model's expressions carried onto `a`'s head (`units`: the views',
/// the unit of the adaptation), `None` where the model has none.
pub fn expressions_of(
    loaded: &LoadedModel,
    a: &Adaptation,
    units: Units,
    how: Transfer,
) -> Option<Carried> {
    let expressions = loaded.model.expressions()?;
    let adapted: Vec<Point3<f64>> = a.vertices.iter().map(|v| a.to_model_frame(v)).collect();
    let scale = loaded.units.metres() / units.metres();
    Some(crate::expressions::transfer(
        &loaded.model.mesh,
        expressions,
        &adapted,
        scale,
        how,
    ))
}

/// The files of `a`'s final mesh for `out` (`.obj` gives the OBJ and its
/// MTL, and the texture's image beside them; anything else a GLB with the
/// texture and the expressions inside), `source` naming the views in the
/// OBJ header.
pub fn mesh_files(
    mesh: &Mesh,
    a: &Adaptation,
    units: Units,
    frame: Frame,
    source: &str,
    out: &Path,
    attached: Attached,
) -> Vec<(PathBuf, Vec<u8>)> {
    let texture = attached.texture;
    // A texture comes with its own UVs (the model's tiles packed).
    let textured;
    let mesh = match texture {
        Some(t) => {
            textured = Mesh {
                uvs: Some(t.uvs.clone()),
                ..mesh.clone()
            };
            &textured
        }
        None => mesh,
    };
    let positions: Vec<Point3<f64>> = match frame {
        Frame::Model => a.vertices.iter().map(|v| a.to_model_frame(v)).collect(),
        Frame::World => a.vertices.clone(),
    };
    let generator = format!("faceadapt {}", env!("CARGO_PKG_VERSION"));
    if extension(out).as_deref() == Some("obj") {
        let mtl_path = out.with_extension("mtl");
        let mtl_name = mtl_path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let frame_text = match frame {
            Frame::Model => "model (x to the subject's left, y up, z out of the face)",
            Frame::World => {
                "world: the views file's rig frame (eq. (1)'s, the calibrated pair's, or for an estimate the frontal camera's; y down)"
            }
        };
        let comment = format!(
            "{generator} adaptation of {source}\nunits: {} (OBJ has no units field)\nframe: {frame_text}",
            units.name()
        );
        let image = texture.map(|t| (texture_path(out, t), t));
        let image_name = image
            .as_ref()
            .and_then(|(p, _)| p.file_name().map(|n| n.to_string_lossy().into_owned()));
        let (obj, mtl) =
            obj_text_textured(mesh, &positions, &comment, &mtl_name, image_name.as_deref());
        // The OBJ first: an error (no such folder) names the file asked for.
        let mut files = vec![
            (out.to_path_buf(), obj.into_bytes()),
            (mtl_path, mtl.into_bytes()),
        ];
        files.extend(image.map(|(p, t)| (p, t.bytes.clone())));
        files
    } else {
        let metres: Vec<Point3<f64>> = positions.iter().map(|p| p * units.metres()).collect();
        let embedded = texture.map(|t| Embedded {
            bytes: &t.bytes,
            mime: t.format.mime(),
        });
        let rotation = match frame {
            Frame::Model => Matrix3::identity(),
            Frame::World => a.pose().rotation(),
        };
        let expressions = attached
            .expressions
            .map(|e| e.transformed(&rotation, units.metres()));
        let morphs = expressions.as_ref().map(|e| Morphs {
            expressions: e,
            sparse: true,
        });
        vec![(
            out.to_path_buf(),
            glb_bytes_textured(mesh, &metres, &generator, embedded, morphs),
        )]
    }
}

/// Writes [`mesh_files`] atomically: all of them, each whole, or none.
pub fn write_mesh(
    mesh: &Mesh,
    a: &Adaptation,
    units: Units,
    frame: Frame,
    source: &str,
    out: &Path,
    attached: Attached,
) -> Result<(), IoError> {
    let files = mesh_files(mesh, a, units, frame, source, out, attached);
    let files: Vec<(&Path, &[u8])> = files.iter().map(|(p, b)| (p.as_path(), &b[..])).collect();
    write_all_atomic(&files)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_prepared_head_is_what_its_obj_gives_and_is_used() {
        let prepared = shipped_head().unwrap().model;
        let fresh = shipped_head_unprepared().unwrap().model;
        let stale = "assets/ict-head/head.prepared is stale: run `cargo run -p xtask -- assets`";
        let (mesh, bytes, warnings) =
            super::super::prepared::parse_prepared(HEAD_PREPARED).expect(stale);
        assert!(mesh == fresh.mesh, "{stale}");
        let centres: Vec<_> = fresh
            .features
            .iter()
            .map(|f| fresh.mesh.positions[f.vertex as usize])
            .collect();
        let fingerprint =
            crate::border::fingerprint(&fresh.mesh, &fresh.owner, fresh.parts.len(), &centres);
        let n = fresh.mesh.positions.len();
        let border =
            crate::border::BorderWeights::from_bytes(bytes, fingerprint, n, fresh.parts.len());
        assert!(border.as_ref() == Some(&fresh.border), "{stale}");
        assert_eq!(warnings, fresh.warnings);
        assert!(prepared.border == fresh.border && prepared.warnings == fresh.warnings);
        assert!(prepared.mesh == fresh.mesh);
        // Weights solved from anything else are solved afresh, not trusted.
        let moved =
            crate::border::BorderWeights::from_bytes(bytes, fingerprint ^ 1, n, fresh.parts.len());
        assert!(moved.is_none());
    }
}
