//! Mesh output: OBJ (+ MTL) and binary glTF (GLB), with recomputed normals.
use std::fmt::Write as _;

use nalgebra::{Point3, Vector3};
use rayon::prelude::*;

use crate::expressions::Carried;
use crate::model::Mesh;

/// Area-weighted vertex normals (unit; zero for an unused vertex).
pub fn vertex_normals(positions: &[Point3<f64>], triangles: &[[u32; 3]]) -> Vec<Vector3<f64>> {
    let mut n = vec![Vector3::zeros(); positions.len()];
    for t in triangles {
        let [a, b, c] = t.map(|i| positions[i as usize]);
        let face = (b - a).cross(&(c - a));
        for &i in t {
            n[i as usize] += face;
        }
    }
    for v in &mut n {
        let len = v.norm();
        if len > 0.0 {
            *v /= len;
        }
    }
    n
}

/// A vertex normal as a GLB has it: an unused vertex's (zero) as `+z`.
fn written_normal(n: Vector3<f64>) -> Vector3<f64> {
    if n.norm() > 0.0 { n } else { Vector3::z() }
}

/// OBJ text of `positions` with the topology and UVs of `mesh`, and the
/// matching MTL text. `comment` goes at the top (units, provenance).
pub fn obj_text(
    mesh: &Mesh,
    positions: &[Point3<f64>],
    comment: &str,
    mtl_name: &str,
) -> (String, String) {
    obj_text_textured(mesh, positions, comment, mtl_name, None)
}

/// [`obj_text`], the MTL naming `texture` (a file beside it) as the
/// diffuse map where one is given.
pub fn obj_text_textured(
    mesh: &Mesh,
    positions: &[Point3<f64>],
    comment: &str,
    mtl_name: &str,
    texture: Option<&str>,
) -> (String, String) {
    let normals = vertex_normals(positions, &mesh.triangles);
    let mut s = String::with_capacity(positions.len() * 80);
    for line in comment.lines() {
        let _ = writeln!(s, "# {line}");
    }
    let _ = writeln!(s, "mtllib {mtl_name}\no head");
    for p in positions {
        let _ = writeln!(s, "v {:.6} {:.6} {:.6}", p.x, p.y, p.z);
    }
    for n in &normals {
        let _ = writeln!(s, "vn {:.6} {:.6} {:.6}", n.x, n.y, n.z);
    }
    if let Some(uv) = &mesh.uvs {
        for t in &uv.texcoords {
            let _ = writeln!(s, "vt {:.6} {:.6}", t[0], t[1]);
        }
    }
    let _ = writeln!(s, "usemtl head");
    for (k, t) in mesh.triangles.iter().enumerate() {
        match &mesh.uvs {
            Some(uv) => {
                let u = uv.triangles[k];
                let _ = writeln!(
                    s,
                    "f {}/{}/{} {}/{}/{} {}/{}/{}",
                    t[0] + 1,
                    u[0] + 1,
                    t[0] + 1,
                    t[1] + 1,
                    u[1] + 1,
                    t[1] + 1,
                    t[2] + 1,
                    u[2] + 1,
                    t[2] + 1
                );
            }
            None => {
                let _ = writeln!(
                    s,
                    "f {}//{} {}//{} {}//{}",
                    t[0] + 1,
                    t[0] + 1,
                    t[1] + 1,
                    t[1] + 1,
                    t[2] + 1,
                    t[2] + 1
                );
            }
        }
    }
    let mtl = match texture {
        None => "# faceadapt head material\nnewmtl head\nKa 0 0 0\nKd 0.8 0.68 0.6\nKs 0.05 0.05 0.05\nNs 10\nd 1\nillum 2\n".to_string(),
        Some(file) => format!("# faceadapt head material\nnewmtl head\nKa 0 0 0\nKd 1 1 1\nKs 0.05 0.05 0.05\nNs 10\nd 1\nillum 2\nmap_Kd {file}\n"),
    };
    (s, mtl)
}

/// A binary glTF 2.0 file of one mesh. `positions` are written as given
/// (the caller converts to metres), normals recomputed; where the mesh has
/// UVs, vertices on UV seams are split so that every glTF vertex has one UV
/// (glTF's V runs down, so `v` becomes `1 - v`).
pub fn glb_bytes(mesh: &Mesh, positions: &[Point3<f64>], generator: &str) -> Vec<u8> {
    glb_bytes_textured(mesh, positions, generator, None, None)
}

/// Morph targets for a GLB: named offsets per mesh vertex, in the units and
/// frame of the positions written (a target whose count of offsets is not
/// the positions' is left out).
#[derive(Clone, Copy, Debug)]
pub struct Morphs<'a> {
    /// The targets: their names (`mesh.extras.targetNames`) and offsets.
    pub expressions: &'a Carried,
    /// Sparse accessors where they take fewer bytes than dense ones.
    pub sparse: bool,
}

/// An image embedded in a GLB: its encoded bytes and MIME type.
#[derive(Clone, Copy, Debug)]
pub struct Embedded<'a> {
    /// PNG or JPEG bytes.
    pub bytes: &'a [u8],
    /// `image/png` or `image/jpeg`.
    pub mime: &'static str,
}

/// [`glb_bytes`], with `texture` as the base colour of the material (read
/// with the mesh's UVs) where one is given, and `morphs` as morph targets
/// (POSITION and NORMAL offsets, weights zero).
pub fn glb_bytes_textured(
    mesh: &Mesh,
    positions: &[Point3<f64>],
    generator: &str,
    texture: Option<Embedded>,
    morphs: Option<Morphs>,
) -> Vec<u8> {
    let normals = vertex_normals(positions, &mesh.triangles);
    // One glTF vertex per (position, uv) pair.
    let mut key_to_index = std::collections::HashMap::new();
    let mut corners: Vec<(u32, Option<u32>)> = Vec::new();
    let mut indices: Vec<u32> = Vec::with_capacity(mesh.triangles.len() * 3);
    for (k, t) in mesh.triangles.iter().enumerate() {
        for (c, &v) in t.iter().enumerate() {
            let key = (v, mesh.uvs.as_ref().map(|uv| uv.triangles[k][c]));
            let next = corners.len() as u32;
            let idx = *key_to_index.entry(key).or_insert_with(|| {
                corners.push(key);
                next
            });
            indices.push(idx);
        }
    }
    let mut bin: Vec<u8> = Vec::new();
    let mut min = [f32::MAX; 3];
    let mut max = [f32::MIN; 3];
    let pos_offset = bin.len();
    for (p, _) in &corners {
        let p = positions[*p as usize];
        for a in 0..3 {
            let v = p[a] as f32;
            min[a] = min[a].min(v);
            max[a] = max[a].max(v);
            bin.extend_from_slice(&v.to_le_bytes());
        }
    }
    let nrm_offset = bin.len();
    for (p, _) in &corners {
        let n = normals[*p as usize];
        let n = written_normal(n);
        for a in 0..3 {
            bin.extend_from_slice(&(n[a] as f32).to_le_bytes());
        }
    }
    let uv_offset = bin.len();
    if let Some(uv) = &mesh.uvs {
        for (_, t) in &corners {
            let t = uv.texcoords[t.unwrap_or(0) as usize];
            bin.extend_from_slice(&t[0].to_le_bytes());
            bin.extend_from_slice(&(1.0 - t[1]).to_le_bytes());
        }
    }
    let idx_offset = bin.len();
    for i in &indices {
        bin.extend_from_slice(&i.to_le_bytes());
    }
    // Morph targets' data, laid out after the base mesh's; their views and
    // accessors are added below, once the base mesh's are.
    // The targets that fit the positions, with their names.
    let (names, offsets): (Vec<&String>, Vec<&Vec<Vector3<f64>>>) = morphs
        .iter()
        .flat_map(|m| m.expressions.names.iter().zip(&m.expressions.offsets))
        .filter(|(_, o)| o.len() == positions.len())
        .unzip();
    let deltas: Vec<[Vec<[f32; 3]>; 2]> = offsets
        .par_iter()
        .map(|offsets| {
            let moved: Vec<Point3<f64>> =
                positions.iter().zip(*offsets).map(|(p, d)| p + d).collect();
            let moved_normals = vertex_normals(&moved, &mesh.triangles);
            let per_corner = |f: &dyn Fn(usize) -> Vector3<f64>| -> Vec<[f32; 3]> {
                corners
                    .iter()
                    .map(|(p, _)| {
                        let d = f(*p as usize);
                        [d.x as f32, d.y as f32, d.z as f32]
                    })
                    .collect()
            };
            [
                per_corner(&|v| offsets[v]),
                per_corner(&|v| written_normal(moved_normals[v]) - written_normal(normals[v])),
            ]
        })
        .collect();
    let sparse = morphs.is_some_and(|m| m.sparse);
    let targets: Vec<[Delta; 2]> = deltas
        .iter()
        .map(|d| d.each_ref().map(|d| Delta::pack(d, sparse, &mut bin)))
        .collect();
    let image_offset = bin.len();
    if let Some(t) = &texture {
        bin.extend_from_slice(t.bytes);
    }
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let n = corners.len();
    let mut views = vec![
        serde_json::json!({"buffer": 0, "byteOffset": pos_offset, "byteLength": n * 12, "target": 34962}),
        serde_json::json!({"buffer": 0, "byteOffset": nrm_offset, "byteLength": n * 12, "target": 34962}),
    ];
    let mut accessors = vec![
        serde_json::json!({"bufferView": 0, "componentType": 5126, "count": n, "type": "VEC3", "min": min, "max": max}),
        serde_json::json!({"bufferView": 1, "componentType": 5126, "count": n, "type": "VEC3"}),
    ];
    let mut attributes = serde_json::json!({"POSITION": 0, "NORMAL": 1});
    if mesh.uvs.is_some() {
        views.push(serde_json::json!({"buffer": 0, "byteOffset": uv_offset, "byteLength": n * 8, "target": 34962}));
        accessors.push(
            serde_json::json!({"bufferView": 2, "componentType": 5126, "count": n, "type": "VEC2"}),
        );
        attributes["TEXCOORD_0"] = serde_json::json!(2);
    }
    views.push(serde_json::json!({"buffer": 0, "byteOffset": idx_offset, "byteLength": indices.len() * 4, "target": 34963}));
    accessors.push(serde_json::json!({"bufferView": views.len() - 1, "componentType": 5125, "count": indices.len(), "type": "SCALAR"}));
    let mut material = serde_json::json!({"name": "skin", "pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.68, 0.6, 1.0], "metallicFactor": 0.0, "roughnessFactor": 0.7}});
    let mut extra = serde_json::Map::new();
    if let Some(t) = texture.filter(|_| mesh.uvs.is_some()) {
        views.push(serde_json::json!({"buffer": 0, "byteOffset": image_offset, "byteLength": t.bytes.len()}));
        extra.insert(
            "images".into(),
            serde_json::json!([{"bufferView": views.len() - 1, "mimeType": t.mime}]),
        );
        // Linear filtering with mipmaps; clamped, so the packed tiles'
        // edges never wrap onto each other.
        extra.insert("samplers".into(), serde_json::json!([{"magFilter": 9729, "minFilter": 9987, "wrapS": 33071, "wrapT": 33071}]));
        extra.insert(
            "textures".into(),
            serde_json::json!([{"sampler": 0, "source": 0}]),
        );
        material["pbrMetallicRoughness"]["baseColorFactor"] =
            serde_json::json!([1.0, 1.0, 1.0, 1.0]);
        material["pbrMetallicRoughness"]["baseColorTexture"] = serde_json::json!({"index": 0});
    }
    let indices_accessor = accessors.len() - 1;
    let mut primitive_targets = Vec::new();
    for [position, normal] in &targets {
        let p = position.accessor(&mut views, &mut accessors, true);
        let q = normal.accessor(&mut views, &mut accessors, false);
        primitive_targets.push(serde_json::json!({"POSITION": p, "NORMAL": q}));
    }
    let mut primitive = serde_json::json!({"attributes": attributes, "indices": indices_accessor, "material": 0, "mode": 4});
    let mut head = serde_json::json!({"name": "head"});
    if !names.is_empty() {
        primitive["targets"] = serde_json::json!(primitive_targets);
        head["weights"] = serde_json::json!(vec![0.0; names.len()]);
        // The convention three.js and Blender read the targets' names from.
        head["extras"] = serde_json::json!({"targetNames": names});
    }
    head["primitives"] = serde_json::json!([primitive]);
    let mut json = serde_json::json!({
        "asset": {"version": "2.0", "generator": generator},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0, "name": "head"}],
        "meshes": [head],
        "materials": [material],
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"byteLength": bin.len()}],
    });
    if let Some(root) = json.as_object_mut() {
        root.extend(extra);
    }
    let mut json = serde_json::to_vec(&json).unwrap_or_default();
    while !json.len().is_multiple_of(4) {
        json.push(b' ');
    }
    let total = 12 + 8 + json.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    out
}

/// One morph target attribute's data in the binary chunk: dense, or sparse
/// (the indices and values of the vertices it moves).
enum Delta {
    Dense {
        offset: usize,
        count: usize,
        min: [f32; 3],
        max: [f32; 3],
    },
    Sparse {
        indices: usize,
        /// Whether the indices are 16-bit (a mesh of at most 65,536
        /// vertices), else 32-bit.
        short: bool,
        values: usize,
        moved: usize,
        count: usize,
        min: [f32; 3],
        max: [f32; 3],
    },
}

impl Delta {
    /// Writes `d` to `bin`, sparse where `sparse` and that is smaller.
    fn pack(d: &[[f32; 3]], sparse: bool, bin: &mut Vec<u8>) -> Delta {
        let count = d.len();
        let mut moved: Vec<u32> = (0..count as u32)
            .filter(|&i| d[i as usize] != [0.0; 3])
            .collect();
        if moved.is_empty() {
            // A sparse accessor lists at least one value (and readers such
            // as the gltf crate want one where there is no buffer view).
            moved.push(0);
        }
        let mut min = [f32::MAX; 3];
        let mut max = [f32::MIN; 3];
        let mut bound = |v: &[f32; 3]| {
            for a in 0..3 {
                min[a] = min[a].min(v[a]);
                max[a] = max[a].max(v[a]);
            }
        };
        d.iter().for_each(&mut bound);
        let put = |bin: &mut Vec<u8>, v: &[f32; 3]| {
            for x in v {
                bin.extend_from_slice(&x.to_le_bytes());
            }
        };
        // 14 or 16 bytes a moved vertex (index and value) against 12 a vertex.
        let short = count <= 1 << 16;
        let index_bytes = if short { 2 } else { 4 };
        if sparse && moved.len() * (12 + index_bytes) < count * 12 {
            let indices = bin.len();
            for &i in &moved {
                match short {
                    // At most 65,535: `count` is at most 65,536.
                    true => bin.extend_from_slice(&(i as u16).to_le_bytes()),
                    false => bin.extend_from_slice(&i.to_le_bytes()),
                }
            }
            // The values (floats) start on a multiple of 4 bytes.
            bin.resize(bin.len().next_multiple_of(4), 0);
            let values = bin.len();
            for &i in &moved {
                put(bin, &d[i as usize]);
            }
            Delta::Sparse {
                indices,
                short,
                values,
                moved: moved.len(),
                count,
                min,
                max,
            }
        } else {
            let offset = bin.len();
            for v in d {
                put(bin, v);
            }
            Delta::Dense {
                offset,
                count,
                min,
                max,
            }
        }
    }

    /// Adds its buffer views and accessor; the accessor's index.
    /// `bounds`: whether the accessor carries min and max (glTF requires
    /// them of a POSITION target).
    fn accessor(
        &self,
        views: &mut Vec<serde_json::Value>,
        accessors: &mut Vec<serde_json::Value>,
        bounds: bool,
    ) -> usize {
        let a = match self {
            Delta::Dense {
                offset,
                count,
                min,
                max,
            } => {
                views.push(serde_json::json!({"buffer": 0, "byteOffset": offset, "byteLength": count * 12, "target": 34962}));
                let mut a = serde_json::json!({"bufferView": views.len() - 1, "componentType": 5126, "count": count, "type": "VEC3"});
                if bounds {
                    a["min"] = serde_json::json!(min);
                    a["max"] = serde_json::json!(max);
                }
                a
            }
            Delta::Sparse {
                indices,
                short,
                values,
                moved,
                count,
                min,
                max,
            } => {
                let (size, kind) = if *short { (2, 5123) } else { (4, 5125) };
                views.push(serde_json::json!({"buffer": 0, "byteOffset": indices, "byteLength": moved * size}));
                views.push(serde_json::json!({"buffer": 0, "byteOffset": values, "byteLength": moved * 12}));
                let mut a = serde_json::json!({"componentType": 5126, "count": count, "type": "VEC3", "sparse": {
                    "count": moved,
                    "indices": {"bufferView": views.len() - 2, "componentType": kind},
                    "values": {"bufferView": views.len() - 1},
                }});
                if bounds {
                    // The vertices not listed are zero.
                    let (min, max) = (min.map(|x| x.min(0.0)), max.map(|x| x.max(0.0)));
                    a["min"] = serde_json::json!(min);
                    a["max"] = serde_json::json!(max);
                }
                a
            }
        };
        accessors.push(a);
        accessors.len() - 1
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::MeshUvs;

    fn quad() -> Mesh {
        Mesh {
            positions: vec![
                Point3::new(0.0, 0.0, 0.0),
                Point3::new(1.0, 0.0, 0.0),
                Point3::new(1.0, 1.0, 0.0),
                Point3::new(0.0, 1.0, 0.0),
            ],
            triangles: vec![[0, 1, 2], [0, 2, 3]],
            uvs: Some(MeshUvs {
                texcoords: vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.5, 0.5]],
                triangles: vec![[0, 1, 2], [4, 2, 3]],
            }),
        }
    }

    #[test]
    fn glb_reads_back_with_the_gltf_crate() {
        let mesh = quad();
        let bytes = glb_bytes(&mesh, &mesh.positions, "test");
        let (doc, buffers, _) = gltf::import_slice(&bytes).expect("a valid GLB");
        let prim = doc.meshes().next().unwrap().primitives().next().unwrap();
        let reader = prim.reader(|b| Some(&buffers[b.index()]));
        let positions: Vec<[f32; 3]> = reader.read_positions().unwrap().collect();
        // Vertex 0 has two UVs (a seam), so it is split: five glTF vertices.
        assert_eq!(positions.len(), 5);
        let normals: Vec<[f32; 3]> = reader.read_normals().unwrap().collect();
        assert!(
            normals.iter().all(|n| (n[2] - 1.0).abs() < 1e-6),
            "counter-clockwise faces face +z"
        );
        assert_eq!(reader.read_indices().unwrap().into_u32().count(), 6);
    }

    #[test]
    fn a_texture_is_embedded_as_the_base_colour() {
        let mesh = quad();
        let png = [0x89, b'P', b'N', b'G', 1, 2, 3];
        let texture = Embedded {
            bytes: &png,
            mime: "image/png",
        };
        let bytes = glb_bytes_textured(&mesh, &mesh.positions, "test", Some(texture), None);
        let doc = gltf::Gltf::from_slice(&bytes).expect("a valid GLB");
        let material = doc.materials().next().unwrap();
        let info = material
            .pbr_metallic_roughness()
            .base_color_texture()
            .unwrap();
        assert_eq!(info.tex_coord(), 0);
        let image = info.texture().source();
        let gltf::image::Source::View { view, mime_type } = image.source() else {
            panic!("the image is not in the binary chunk");
        };
        assert_eq!(mime_type, "image/png");
        let bin = doc.blob.as_deref().unwrap();
        assert_eq!(&bin[view.offset()..view.offset() + view.length()], &png);
        let (_, mtl) = obj_text_textured(&mesh, &mesh.positions, "", "head.mtl", Some("head.png"));
        assert!(mtl.contains("map_Kd head.png\n"), "{mtl}");
    }

    #[test]
    fn morph_targets_read_back_dense_or_sparse_with_their_names() {
        let mesh = quad();
        let names = vec!["lift".to_string(), "still".to_string()];
        let mut lift = vec![Vector3::zeros(); 4];
        lift[2] = Vector3::new(0.0, 0.0, 0.5);
        let carried = Carried {
            names: names.clone(),
            offsets: vec![lift, vec![Vector3::zeros(); 4]],
        };
        let mut sizes = Vec::new();
        for sparse in [false, true] {
            let morphs = Morphs {
                expressions: &carried,
                sparse,
            };
            let bytes = glb_bytes_textured(&mesh, &mesh.positions, "test", None, Some(morphs));
            let (doc, buffers, _) = gltf::import_slice(&bytes).expect("a valid GLB");
            let glb = gltf::Glb::from_slice(&bytes).unwrap();
            sizes.push(glb.bin.as_ref().map_or(0, |b| b.len()));
            let json: serde_json::Value = serde_json::from_slice(&glb.json).unwrap();
            assert_eq!(
                json["meshes"][0]["extras"]["targetNames"],
                serde_json::json!(names)
            );
            assert_eq!(json["meshes"][0]["weights"], serde_json::json!([0.0, 0.0]));
            let prim = doc.meshes().next().unwrap().primitives().next().unwrap();
            let reader = prim.reader(|b| Some(&buffers[b.index()]));
            let positions: Vec<[f32; 3]> = reader.read_positions().unwrap().collect();
            let targets: Vec<_> = reader.read_morph_targets().collect();
            assert_eq!(targets.len(), 2);
            let (p, n, _) = &targets[0];
            let dp: Vec<[f32; 3]> = p.clone().unwrap().collect();
            // Mesh vertex 2 is the glTF vertex at (1, 1, 0).
            for (q, d) in positions.iter().zip(&dp) {
                let want = if *q == [1.0, 1.0, 0.0] { 0.5 } else { 0.0 };
                assert_eq!(d, &[0.0, 0.0, want], "{q:?} {sparse}");
            }
            // The lifted corner tilts the normals of the triangles at it.
            let dn: Vec<[f32; 3]> = n.clone().unwrap().collect();
            assert!(dn.iter().any(|d| d[0] != 0.0 || d[1] != 0.0));
            let still: Vec<[f32; 3]> = targets[1].0.clone().unwrap().collect();
            assert!(still.iter().all(|d| *d == [0.0; 3]));
            let accessor = prim.morph_targets().next().unwrap().positions().unwrap();
            assert_eq!(accessor.sparse().is_some(), sparse);
            if let Some(s) = accessor.sparse() {
                // Four vertices: 16-bit indices, and the values after them
                // on a multiple of four bytes.
                assert!(matches!(
                    s.indices().index_type(),
                    gltf::accessor::sparse::IndexType::U16
                ));
                assert_eq!(s.values().view().offset() % 4, 0);
            }
        }
        assert!(sizes[1] < sizes[0], "{sizes:?}");
    }

    #[test]
    fn obj_round_trips_through_our_reader() {
        let mesh = quad();
        let (obj, _) = obj_text(&mesh, &mesh.positions, "units: cm", "head.mtl");
        assert!(obj.starts_with("# units: cm"));
        let back = super::super::obj::parse_obj(&obj, std::path::Path::new("x.obj")).unwrap();
        assert_eq!(back.positions, mesh.positions);
        assert_eq!(back.triangles, mesh.triangles);
        assert_eq!(back.uvs.unwrap().triangles, mesh.uvs.unwrap().triangles);
    }
}
