//! A mesh from a glTF or GLB file: the first mesh's first primitive, its
//! positions, triangles and first texture coordinates.
//!
//! The `gltf` crate's importer panics or allocates without bound on some
//! broken files (a GLB header whose length underflows, a buffer URI with
//! bad percent-encoding, a buffer view past its buffer), so the container,
//! the buffers and every range read are checked here before the crate sees
//! them, and images are never loaded.
use std::path::Path;

use gltf::accessor::{DataType, Dimensions};
use nalgebra::Point3;

use super::IoError;
use super::read::{DATA_LIMIT, read_bytes};
use crate::model::{MAX_TRIANGLES, MAX_VERTICES, Mesh, MeshUvs};

/// Reads `path` (`.gltf` or `.glb`) as a mesh.
pub fn read_gltf(path: &Path) -> Result<Mesh, IoError> {
    let bytes = read_bytes(path, DATA_LIMIT)?;
    parse_gltf(&bytes, path, &|p| read_bytes(p, DATA_LIMIT))
}

/// Parses glTF or GLB `bytes` as a mesh; `path` names the file in errors
/// and anchors buffer URIs, whose files `load` reads.
pub fn parse_gltf(
    bytes: &[u8],
    path: &Path,
    load: &dyn Fn(&Path) -> Result<Vec<u8>, IoError>,
) -> Result<Mesh, IoError> {
    let bad = |m: String| IoError::parse(path, 0, m);
    let (json, bin) = if bytes.starts_with(b"glTF") {
        glb_chunks(bytes).map_err(|m| bad(format!("not a valid GLB: {m}")))?
    } else {
        (bytes, None)
    };
    let root = gltf::json::Root::from_slice(json)
        .map_err(|e| bad(format!("not a readable glTF file: {e}")))?;
    // gltf-json 1.4's validation indexes the accessors with each POSITION
    // before it checks the index.
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, prim) in mesh.primitives.iter().enumerate() {
            if let Some(index) = prim
                .attributes
                .values()
                .find(|i| i.value() >= root.accessors.len())
            {
                return Err(bad(format!(
                    "meshes[{m}].primitives[{p}].attributes: accessor {} does not exist (there are {})",
                    index.value(),
                    root.accessors.len()
                )));
            }
        }
    }
    let doc = gltf::Document::from_json(root).map_err(|e| bad(invalid(e)))?;
    let prim = doc
        .meshes()
        .next()
        .and_then(|m| m.primitives().next())
        .ok_or_else(|| bad("the file holds no mesh".into()))?;
    if prim.mode() != gltf::mesh::Mode::Triangles {
        return Err(bad(format!(
            "meshes[0].primitives[0].mode: {:?}; faceadapt reads triangles",
            prim.mode()
        )));
    }
    let position = prim
        .get(&gltf::Semantic::Positions)
        .ok_or_else(|| bad("the mesh has no POSITION attribute".into()))?;
    let texcoord = prim.get(&gltf::Semantic::TexCoords(0));
    let indices = prim.indices();
    // The buffers those accessors read, loaded once each.
    let mut buffers: Vec<Option<Vec<u8>>> = vec![None; doc.buffers().count()];
    let accessors = [Some(&position), indices.as_ref(), texcoord.as_ref()];
    for (accessor, what) in accessors.iter().zip(["POSITION", "indices", "TEXCOORD_0"]) {
        let Some(accessor) = accessor else { continue };
        let field = format!("accessors[{}] ({what})", accessor.index());
        check_type(accessor, what).map_err(|m| bad(format!("{field}: {m}")))?;
        if accessor.sparse().is_some() {
            return Err(bad(format!("{field}: sparse accessors are not read")));
        }
        let most = if what == "indices" {
            3 * MAX_TRIANGLES
        } else {
            MAX_VERTICES
        };
        if accessor.count() > most {
            return Err(bad(format!(
                "{field}: {} elements; a model may have at most {MAX_VERTICES} vertices and {MAX_TRIANGLES} triangles (docs/reliability.md)",
                accessor.count()
            )));
        }
        let view = accessor
            .view()
            .ok_or_else(|| bad(format!("{field}: sparse accessors are not read")))?;
        let buffer = view.buffer();
        if buffers[buffer.index()].is_none() {
            buffers[buffer.index()] = Some(load_buffer(path, &buffer, bin, load)?);
        }
        let data = buffers[buffer.index()].as_deref().unwrap_or_default();
        check_range(accessor, &view, data.len()).map_err(|m| bad(format!("{field}: {m}")))?;
    }
    let reader = prim.reader(|b| buffers.get(b.index()).and_then(|d| d.as_deref()));
    let positions: Vec<Point3<f64>> = reader
        .read_positions()
        .ok_or_else(|| bad("the mesh has no POSITION attribute".into()))?
        .map(|p| Point3::new(p[0] as f64, p[1] as f64, p[2] as f64))
        .collect();
    let indices: Vec<u32> = match reader.read_indices() {
        Some(i) => i.into_u32().collect(),
        None => (0..positions.len() as u32).collect(),
    };
    if !indices.len().is_multiple_of(3) || indices.iter().any(|&i| i as usize >= positions.len()) {
        return Err(bad(
            "the indices do not form triangles over the vertices".into()
        ));
    }
    let triangles: Vec<[u32; 3]> = indices
        .chunks_exact(3)
        .map(|c| [c[0], c[1], c[2]])
        .collect();
    let uvs = reader.read_tex_coords(0).map(|t| MeshUvs {
        texcoords: t.into_f32().map(|[u, v]| [u, 1.0 - v]).collect(),
        triangles: triangles.clone(),
    });
    if positions.is_empty() || triangles.is_empty() {
        return Err(bad("no vertices or no faces: not a mesh".into()));
    }
    Ok(Mesh {
        positions,
        triangles,
        uvs,
    })
}

/// A GLB's JSON chunk and its binary chunk, if any, after checking every
/// length against the bytes there are.
fn glb_chunks(bytes: &[u8]) -> Result<(&[u8], Option<&[u8]>), String> {
    let word = |at: usize| -> Option<u32> {
        let b = bytes.get(at..at + 4)?;
        Some(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    };
    let (Some(version), Some(length)) = (word(4), word(8)) else {
        return Err(format!(
            "{} bytes, less than its 12-byte header",
            bytes.len()
        ));
    };
    if version != 2 {
        return Err(format!("version {version}; glTF 2 is read"));
    }
    if length as usize != bytes.len() {
        return Err(format!(
            "the header gives a length of {length} bytes, the file has {}",
            bytes.len()
        ));
    }
    let mut chunks = Vec::new();
    let mut at = 12;
    while at < bytes.len() {
        let (Some(len), Some(kind)) = (word(at), word(at + 4)) else {
            return Err(format!("a chunk header at byte {at} is cut off"));
        };
        let start = at + 8;
        let end = start
            .checked_add(len as usize)
            .filter(|&e| e <= bytes.len())
            .ok_or_else(|| {
                format!("the chunk at byte {at} claims {len} bytes, past the end of the file")
            })?;
        chunks.push((kind.to_le_bytes(), &bytes[start..end]));
        at = end;
    }
    match chunks.as_slice() {
        [([b'J', b'S', b'O', b'N'], json), rest @ ..] => {
            let bin = rest
                .iter()
                .find(|(kind, _)| kind == b"BIN\0")
                .map(|(_, b)| *b);
            Ok((json, bin))
        }
        _ => Err("the first chunk is not JSON".into()),
    }
}

/// The validation errors, the first few of them.
fn invalid(e: gltf::Error) -> String {
    match e {
        gltf::Error::Validation(errors) => {
            let shown: Vec<String> = errors
                .iter()
                .take(3)
                .map(|(path, error)| format!("{path}: {error}"))
                .collect();
            let more = match errors.len() {
                n if n > 3 => format!(" (and {} more)", n - 3),
                _ => String::new(),
            };
            format!("invalid glTF: {}{more}", shown.join("; "))
        }
        e => format!("not a readable glTF file: {e}"),
    }
}

/// Only the component types the mesh reader knows for each attribute.
fn check_type(a: &gltf::Accessor, what: &str) -> Result<(), String> {
    let ok = match what {
        "POSITION" => a.dimensions() == Dimensions::Vec3 && a.data_type() == DataType::F32,
        "indices" => {
            a.dimensions() == Dimensions::Scalar
                && matches!(a.data_type(), DataType::U8 | DataType::U16 | DataType::U32)
        }
        _ => {
            a.dimensions() == Dimensions::Vec2
                && matches!(a.data_type(), DataType::F32 | DataType::U8 | DataType::U16)
        }
    };
    if ok {
        Ok(())
    } else {
        Err(format!(
            "{:?} {:?} is not a type glTF allows here",
            a.dimensions(),
            a.data_type()
        ))
    }
}

/// Whether every element the accessor reads lies in its view, and the view
/// in its buffer of `buffer_len` bytes.
fn check_range(
    a: &gltf::Accessor,
    view: &gltf::buffer::View,
    buffer_len: usize,
) -> Result<(), String> {
    let view_end = view.offset().checked_add(view.length());
    if view_end.is_none_or(|end| end > buffer_len) {
        return Err(format!(
            "bufferViews[{}] ({} bytes at {}) runs past its buffer of {buffer_len} bytes",
            view.index(),
            view.length(),
            view.offset()
        ));
    }
    let size = a.size();
    let stride = view.stride().unwrap_or(size);
    if stride < size {
        return Err(format!(
            "bufferViews[{}].byteStride {stride} is less than an element's {size} bytes",
            view.index()
        ));
    }
    if a.count() == 0 {
        return Err("holds no elements".into());
    }
    let end = (a.count() - 1)
        .checked_mul(stride)
        .and_then(|s| s.checked_add(a.offset()))
        .and_then(|s| s.checked_add(size));
    if end.is_none_or(|end| end > view.length()) {
        return Err(format!(
            "{} elements of {size} bytes from byte {} run past bufferViews[{}] of {} bytes",
            a.count(),
            a.offset(),
            view.index(),
            view.length()
        ));
    }
    Ok(())
}

/// A buffer's bytes: the GLB's binary chunk, a base64 `data:` URI or a
/// file beside `path`.
fn load_buffer(
    path: &Path,
    buffer: &gltf::Buffer,
    bin: Option<&[u8]>,
    load: &dyn Fn(&Path) -> Result<Vec<u8>, IoError>,
) -> Result<Vec<u8>, IoError> {
    let field = format!("buffers[{}]", buffer.index());
    let bad = |m: String| IoError::parse(path, 0, format!("{field}: {m}"));
    let data = match buffer.source() {
        gltf::buffer::Source::Bin => bin
            .ok_or_else(|| bad("has no uri and the file has no binary chunk".into()))?
            .to_vec(),
        gltf::buffer::Source::Uri(uri) if uri.starts_with("data:") => {
            let (head, body) = uri.split_once(',').unwrap_or((uri, ""));
            if !head.ends_with(";base64") {
                return Err(bad("a data URI that is not base64".into()));
            }
            base64::decode(body).map_err(|e| bad(format!("a data URI that is not base64: {e}")))?
        }
        gltf::buffer::Source::Uri(uri) => {
            let name = percent_decoded(uri).ok_or_else(|| {
                bad(format!(
                    "uri {}: invalid percent-encoding",
                    super::quoted(uri)
                ))
            })?;
            if name.contains(':') || Path::new(&name).is_absolute() {
                return Err(bad(format!(
                    "uri {}: only a path relative to the glTF file is read",
                    super::quoted(uri)
                )));
            }
            load(&path.parent().unwrap_or(Path::new(".")).join(name))?
        }
    };
    if data.len() < buffer.length() {
        return Err(bad(format!(
            "byteLength is {}, the data has {} bytes",
            buffer.length(),
            data.len()
        )));
    }
    Ok(data)
}

/// A URI's `%XX` escapes decoded, `None` where one is malformed or the
/// result is not UTF-8.
fn percent_decoded(uri: &str) -> Option<String> {
    let bytes = uri.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let hex = bytes.get(i + 1..i + 3)?;
            if !hex.iter().all(u8::is_ascii_hexdigit) {
                return None;
            }
            out.push(u8::from_str_radix(std::str::from_utf8(hex).ok()?, 16).ok()?);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}
