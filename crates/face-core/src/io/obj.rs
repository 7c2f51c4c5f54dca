//! Wavefront OBJ reading that keeps the file's vertex numbering.
//!
//! Model definitions name feature nodes and parts by vertex index, so the
//! index of a vertex must be its position among the file's `v` lines.
//! `tobj` renumbers vertices in order of first use (per object and
//! material), which would silently break every such index, hence this
//! small reader: `v`, `vt` and `f` (polygons fanned into triangles, negative
//! indices, `v`, `v/vt`, `v//vn`, `v/vt/vn`); other statements are ignored.
use std::path::Path;

use nalgebra::Point3;

use super::read::{DATA_LIMIT, read_text};
use super::{IoError, quoted};
use crate::model::{MAX_TRIANGLES, MAX_VERTICES};
use crate::model::{Mesh, MeshUvs};

/// Reads an OBJ file.
pub fn read_obj(path: &Path) -> Result<Mesh, IoError> {
    parse_obj(&read_text(path, DATA_LIMIT)?, path)
}

/// Parses OBJ text; `path` only names the source in errors.
pub fn parse_obj(text: &str, path: &Path) -> Result<Mesh, IoError> {
    let mut positions = Vec::new();
    let mut texcoords = Vec::new();
    let mut triangles = Vec::new();
    let mut uv_triangles = Vec::new();
    let mut all_have_uv = true;
    for (i, line) in text.lines().enumerate() {
        let line_no = i + 1;
        let err = |m: String| IoError::parse(path, line_no, m);
        let mut it = line.split_whitespace();
        match it.next() {
            Some("v") => {
                let c = numbers::<3>(&mut it)
                    .ok_or_else(|| err("a vertex needs three finite numbers: 'v x y z'".into()))?;
                if positions.len() == MAX_VERTICES {
                    return Err(err(format!(
                        "more than {MAX_VERTICES} vertices, the most a model may have (docs/reliability.md)"
                    )));
                }
                positions.push(Point3::new(c[0], c[1], c[2]));
            }
            Some("vt") => {
                let c = numbers::<2>(&mut it).ok_or_else(|| {
                    err("a texture coordinate needs two finite numbers: 'vt u v'".into())
                })?;
                texcoords.push([c[0] as f32, c[1] as f32]);
            }
            Some("f") => {
                let mut corners = Vec::with_capacity(4);
                for token in it {
                    let mut parts = token.split('/');
                    let v = resolve(parts.next(), positions.len()).ok_or_else(|| {
                        err(format!(
                            "bad vertex reference {} ({} vertices so far)",
                            quoted(token),
                            positions.len()
                        ))
                    })?;
                    let vt = match parts.next() {
                        Some("") | None => None,
                        s => Some(resolve(s, texcoords.len()).ok_or_else(|| {
                            err(format!("bad texture reference {}", quoted(token)))
                        })?),
                    };
                    corners.push((v, vt));
                }
                if corners.len() < 3 {
                    return Err(err(format!(
                        "a face needs at least three corners, got {}",
                        corners.len()
                    )));
                }
                if triangles.len() + corners.len() > MAX_TRIANGLES {
                    return Err(err(format!(
                        "more than {MAX_TRIANGLES} triangles, the most a model may have (docs/reliability.md)"
                    )));
                }
                for k in 1..corners.len() - 1 {
                    let tri = [corners[0], corners[k], corners[k + 1]];
                    triangles.push(tri.map(|c| c.0));
                    match (tri[0].1, tri[1].1, tri[2].1) {
                        (Some(a), Some(b), Some(c)) => uv_triangles.push([a, b, c]),
                        _ => all_have_uv = false,
                    }
                }
            }
            _ => {}
        }
    }
    if positions.is_empty() || triangles.is_empty() {
        return Err(IoError::parse(
            path,
            0,
            "no vertices or no faces: not a mesh",
        ));
    }
    let uvs = (all_have_uv && !texcoords.is_empty()).then_some(MeshUvs {
        texcoords,
        triangles: uv_triangles,
    });
    Ok(Mesh {
        positions,
        triangles,
        uvs,
    })
}

fn numbers<const N: usize>(it: &mut std::str::SplitWhitespace<'_>) -> Option<[f64; N]> {
    let mut out = [0.0; N];
    for o in &mut out {
        *o = it.next()?.parse::<f64>().ok().filter(|v| v.is_finite())?;
    }
    Some(out)
}

/// A 1-based (or negative, relative) OBJ index to a 0-based one.
fn resolve(token: Option<&str>, count: usize) -> Option<u32> {
    let i: i64 = token?.parse().ok()?;
    let idx = if i > 0 { i - 1 } else { count as i64 + i };
    (idx >= 0 && (idx as usize) < count).then_some(idx as u32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keeps_the_file_numbering_and_fans_polygons() {
        let text = "# quad and a triangle\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 9 9 9\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1 2/2 3/3 4/4\nf -1/-1 -2/-2 -3/-3\n";
        let mesh = parse_obj(text, Path::new("t.obj")).unwrap();
        assert_eq!(mesh.positions.len(), 5);
        assert_eq!(mesh.triangles, vec![[0, 1, 2], [0, 2, 3], [4, 3, 2]]);
        assert_eq!(mesh.uvs.unwrap().triangles[2], [3, 2, 1]);
    }

    #[test]
    fn errors_name_the_line() {
        let e = parse_obj("v 0 0 0\nv 1 0\n", Path::new("bad.obj"))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("bad.obj:2:"), "{e}");
        let e = parse_obj("v 0 0 0\nf 1 2 3\n", Path::new("bad.obj"))
            .unwrap_err()
            .to_string();
        assert!(e.contains(":2:") && e.contains("vertex reference"), "{e}");
        let e = parse_obj("just text\n", Path::new("x.obj"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("not a mesh"), "{e}");
        let e = parse_obj("v nan 0 0\n", Path::new("x.obj"))
            .unwrap_err()
            .to_string();
        assert!(e.contains(":1:"), "{e}");
    }
}
