//! A model prepared ahead: its mesh and its border weights — parsing the
//! OBJ and solving the harmonic systems were 48 of the shipped head's 54 ms
//! — in a compact binary form, `face-prepared/1`. `cargo run -p xtask --
//! assets` writes the shipped head's (`assets/ict-head/head.prepared`);
//! [`super::output::shipped_head`] loads it, and solves afresh where it
//! does not fit (a test checks that it does, and equals what is solved).
use nalgebra::Point3;

use crate::model::{Mesh, MeshUvs, Model};

const MAGIC: &[u8] = b"face-prepared/1\n";

/// What [`parse_prepared`] gives: the mesh, the border weights (as bytes)
/// and the warnings of the model's construction.
pub(crate) type Prepared<'a> = (Mesh, &'a [u8], Vec<String>);

/// `model`'s mesh, border weights and the warnings of its construction.
pub fn prepared_bytes(model: &Model) -> Vec<u8> {
    let mesh = &model.mesh;
    let mut out = MAGIC.to_vec();
    let mut put = |n: usize, words: &mut dyn Iterator<Item = [u8; 4]>| {
        out.extend((n as u64).to_le_bytes());
        out.extend(words.flatten());
    };
    // Positions as two words each of their f64 coordinates (exact).
    put(
        6 * mesh.positions.len(),
        &mut mesh
            .positions
            .iter()
            .flat_map(|p| p.coords.iter().copied())
            .flat_map(|c| {
                let b = c.to_le_bytes();
                [[b[0], b[1], b[2], b[3]], [b[4], b[5], b[6], b[7]]]
            }),
    );
    put(
        3 * mesh.triangles.len(),
        &mut mesh.triangles.iter().flatten().map(|i| i.to_le_bytes()),
    );
    let uvs = mesh.uvs.as_ref();
    put(
        2 * uvs.map_or(0, |u| u.texcoords.len()),
        &mut uvs
            .into_iter()
            .flat_map(|u| u.texcoords.iter().flatten().map(|t| t.to_le_bytes())),
    );
    put(
        3 * uvs.map_or(0, |u| u.triangles.len()),
        &mut uvs
            .into_iter()
            .flat_map(|u| u.triangles.iter().flatten().map(|i| i.to_le_bytes())),
    );
    let border = model.border.to_bytes();
    out.extend((border.len() as u64).to_le_bytes());
    out.extend(border);
    out.extend((model.warnings.len() as u64).to_le_bytes());
    for w in &model.warnings {
        out.extend((w.len() as u64).to_le_bytes());
        out.extend(w.as_bytes());
    }
    out
}

/// The mesh, border bytes and warnings of [`prepared_bytes`], `None` where
/// `bytes` are not such.
pub(crate) fn parse_prepared(bytes: &[u8]) -> Option<Prepared<'_>> {
    let mut c = Cursor(bytes.strip_prefix(MAGIC)?);
    let words = c.words(|b| b)?;
    let coords: Vec<f64> = words
        .chunks_exact(2)
        .map(|w| {
            let [a, b] = [w[0], w[1]];
            f64::from_le_bytes([a[0], a[1], a[2], a[3], b[0], b[1], b[2], b[3]])
        })
        .collect();
    let positions: Vec<Point3<f64>> = coords
        .chunks_exact(3)
        .map(|p| Point3::new(p[0], p[1], p[2]))
        .collect();
    let triangles = corners(&c.words(u32::from_le_bytes)?);
    let texcoords: Vec<[f32; 2]> = c
        .words(f32::from_le_bytes)?
        .chunks_exact(2)
        .map(|t| [t[0], t[1]])
        .collect();
    let uv_triangles = corners(&c.words(u32::from_le_bytes)?);
    let uvs = (!texcoords.is_empty()).then_some(MeshUvs {
        texcoords,
        triangles: uv_triangles,
    });
    let n = c.count()?;
    let border = c.take(n)?;
    let warnings = (0..c.count()?)
        .map(|_| {
            let n = c.count()?;
            String::from_utf8(c.take(n)?.to_vec()).ok()
        })
        .collect::<Option<Vec<String>>>()?;
    let mesh = Mesh {
        positions,
        triangles,
        uvs,
    };
    c.0.is_empty().then_some((mesh, border, warnings))
}

fn corners(indices: &[u32]) -> Vec<[u32; 3]> {
    indices
        .chunks_exact(3)
        .map(|t| [t[0], t[1], t[2]])
        .collect()
}

/// The bytes still to read.
struct Cursor<'a>(&'a [u8]);

impl<'a> Cursor<'a> {
    fn take(&mut self, n: usize) -> Option<&'a [u8]> {
        let (head, tail) = self.0.split_at_checked(n)?;
        self.0 = tail;
        Some(head)
    }
    fn count(&mut self) -> Option<usize> {
        usize::try_from(u64::from_le_bytes(self.take(8)?.try_into().ok()?)).ok()
    }
    /// A count of 4-byte words, then the words, each made a `T` by `word`.
    fn words<T>(&mut self, word: impl Fn([u8; 4]) -> T) -> Option<Vec<T>> {
        let n = self.count()?;
        let bytes = self.take(n.checked_mul(4)?)?;
        Some(
            bytes
                .chunks_exact(4)
                .map(|b| word([b[0], b[1], b[2], b[3]]))
                .collect(),
        )
    }
}
