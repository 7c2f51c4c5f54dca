//! Border nodes: vertices that belong to no part follow their neighbours.
//!
//! The paper leaves one row of border nodes between parts and places each by
//! linear interpolation of its neighbouring part nodes. The natural
//! generalisation to a border of any width is harmonic interpolation of the
//! displacements: every border node's displacement is the mean of its mesh
//! neighbours' (uniform graph Laplacian, `L d = 0` on the border, the part
//! nodes' displacements fixed). For a one-row border whose neighbours all
//! belong to parts this *is* the paper's rule.
//!
//! Each part moves its nodes by an affine map `x -> M x + b`, so the
//! displacement it imposes, `(M - I) x + b`, is linear in the twelve numbers
//! of `(M - I, b)`. The harmonic solution is therefore a fixed linear
//! combination: for each border node `v` and part `k` we precompute, once per
//! model, the harmonic extensions `w_k(v)` of the part's indicator and
//! `g_k(v)` of `x` times that indicator. Then
//! `d(v) = sum_k (M_k - I) g_k(v) + b_k w_k(v)`: 12 multiply-adds per part
//! and vertex, no solve and no allocation per adaptation.
use nalgebra::{Matrix3, Point3, Vector3};
use rayon::prelude::*;

use crate::model::Mesh;
use crate::modes::Modes;

/// Precomputed harmonic weights of the border nodes.
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct BorderWeights {
    parts: usize,
    /// For each vertex, its row in `weights`, or `u32::MAX` for a part node
    /// (or a border node that stays rigid, with `NO_ROW_RIGID`).
    row_of: Vec<u32>,
    /// `stride` numbers per border row: `g_k.x, g_k.y, g_k.z, w_k` for each
    /// part, zero-padded to a multiple of [`LANES`].
    weights: Vec<f32>,
    stride: usize,
    /// [`fingerprint`] of what the weights were solved from.
    fingerprint: u64,
}

/// A hash (FNV-1a) of everything the border weights depend on: the mesh,
/// which part owns each vertex, the number of parts and the spline centres.
/// Prepared weights are used only where it matches.
pub(crate) fn fingerprint(
    mesh: &Mesh,
    owner: &[Option<u32>],
    parts: usize,
    centres: &[Point3<f64>],
) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |bytes: &[u8]| {
        for &b in bytes {
            h = (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3);
        }
    };
    for p in mesh.positions.iter().chain(centres) {
        for c in p.coords.iter() {
            eat(&c.to_le_bytes());
        }
    }
    for t in &mesh.triangles {
        for v in t {
            eat(&v.to_le_bytes());
        }
    }
    for o in owner {
        eat(&o.unwrap_or(u32::MAX).to_le_bytes());
    }
    eat(&(parts as u64).to_le_bytes());
    h
}

const NO_ROW: u32 = u32::MAX;
const LANES: usize = 8;

/// An affine map `x -> linear * x + offset` in the model frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Affine {
    /// The linear part `M` (rotation times stretch for a face part).
    pub linear: Matrix3<f64>,
    /// The offset `b`.
    pub offset: Vector3<f64>,
}

impl Affine {
    /// The identity map.
    pub const IDENTITY: Affine = Affine {
        linear: Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0),
        offset: Vector3::new(0.0, 0.0, 0.0),
    };

    /// Applies the map.
    pub fn apply(&self, p: &Point3<f64>) -> Point3<f64> {
        Point3::from(self.linear * p.coords + self.offset)
    }
}

/// Undirected vertex adjacency in compressed rows.
pub(crate) fn adjacency(vertex_count: usize, triangles: &[[u32; 3]]) -> (Vec<u32>, Vec<u32>) {
    let mut edges: Vec<(u32, u32)> = Vec::with_capacity(triangles.len() * 6);
    for t in triangles {
        for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            if a != b {
                edges.push((a, b));
                edges.push((b, a));
            }
        }
    }
    edges.sort_unstable();
    edges.dedup();
    let mut start = vec![0u32; vertex_count + 1];
    for &(a, _) in &edges {
        start[a as usize + 1] += 1;
    }
    for i in 0..vertex_count {
        start[i + 1] += start[i];
    }
    (start, edges.into_iter().map(|(_, b)| b).collect())
}

impl BorderWeights {
    /// The weights as bytes (`io::prepared`): the counts, then `row_of` and
    /// `weights`, little-endian.
    pub(crate) fn to_bytes(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(24 + 4 * (self.row_of.len() + self.weights.len()));
        for n in [
            self.fingerprint,
            self.parts as u64,
            self.stride as u64,
            self.row_of.len() as u64,
            self.weights.len() as u64,
        ] {
            out.extend(n.to_le_bytes());
        }
        out.extend(self.row_of.iter().flat_map(|r| r.to_le_bytes()));
        out.extend(self.weights.iter().flat_map(|w| w.to_le_bytes()));
        out
    }

    /// The weights of [`Self::to_bytes`], `None` where the bytes are not
    /// such or were solved from other inputs than those of `fingerprint`,
    /// `vertices` vertices and `parts` parts.
    pub(crate) fn from_bytes(
        bytes: &[u8],
        fingerprint: u64,
        vertices: usize,
        parts: usize,
    ) -> Option<BorderWeights> {
        let word = |k: usize| -> Option<u64> {
            Some(u64::from_le_bytes(
                bytes.get(8 * k..8 * k + 8)?.try_into().ok()?,
            ))
        };
        let count = |k: usize| -> Option<usize> { usize::try_from(word(k)?).ok() };
        if word(0)? != fingerprint {
            return None;
        }
        let (p, stride, rows, weights) = (count(1)?, count(2)?, count(3)?, count(4)?);
        let end = 40usize
            .checked_add(rows.checked_mul(4)?)?
            .checked_add(weights.checked_mul(4)?)?;
        if p != parts
            || rows != vertices
            || end != bytes.len()
            || stride == 0
            || weights % stride != 0
        {
            return None;
        }
        let words = |from: usize, n: usize| {
            bytes[from..from + 4 * n]
                .chunks_exact(4)
                .map(|c| [c[0], c[1], c[2], c[3]])
        };
        let row_of: Vec<u32> = words(40, rows).map(u32::from_le_bytes).collect();
        let weights: Vec<f32> = words(40 + 4 * rows, weights)
            .map(f32::from_le_bytes)
            .collect();
        let table_rows = weights.len() / stride;
        if row_of
            .iter()
            .any(|&r| r != NO_ROW && r as usize >= table_rows)
        {
            return None;
        }
        Some(BorderWeights {
            parts,
            row_of,
            weights,
            stride,
            fingerprint,
        })
    }

    /// Solves the harmonic systems once. Border vertices in a connected
    /// piece that touches no part (a loose eyeball, say) cannot be
    /// interpolated: they stay rigid, and a warning says how many.
    pub(crate) fn new(
        mesh: &Mesh,
        owner: &[Option<u32>],
        parts: usize,
        centres: &[Point3<f64>],
    ) -> Result<(BorderWeights, Vec<String>), String> {
        let n = mesh.positions.len();
        let (start, nbr) = adjacency(n, &mesh.triangles);
        let neighbours = |v: usize| &nbr[start[v] as usize..start[v + 1] as usize];
        // Border vertices reachable from a part through border vertices.
        let mut anchored = vec![false; n];
        let mut stack: Vec<usize> = (0..n)
            .filter(|&v| {
                owner[v].is_none() && neighbours(v).iter().any(|&u| owner[u as usize].is_some())
            })
            .collect();
        for &v in &stack {
            anchored[v] = true;
        }
        while let Some(v) = stack.pop() {
            for &u in neighbours(v) {
                let u = u as usize;
                if owner[u].is_none() && !anchored[u] {
                    anchored[u] = true;
                    stack.push(u);
                }
            }
        }
        let mut row_of = vec![NO_ROW; n];
        let mut rows = 0u32;
        for v in 0..n {
            if anchored[v] {
                row_of[v] = rows;
                rows += 1;
            }
        }
        let loose = (0..n)
            .filter(|&v| owner[v].is_none() && !anchored[v])
            .count();
        let mut warnings = Vec::new();
        if loose > 0 {
            warnings.push(format!(
                "{loose} border vertices touch no part through the mesh: no part moves them (only the guide spline does, where used)"
            ));
        }
        let cols = 4 * parts;
        let rows_us = rows as usize;
        let mut rhs = faer::Mat::<f64>::zeros(rows_us, cols);
        if rows_us > 0 && parts > 0 {
            let mut triplets = Vec::new();
            for v in 0..n {
                let r = row_of[v];
                if r == NO_ROW {
                    continue;
                }
                triplets.push(faer::sparse::Triplet::new(
                    r as usize,
                    r as usize,
                    neighbours(v).len() as f64,
                ));
                for &u in neighbours(v) {
                    let u = u as usize;
                    match owner[u] {
                        Some(k) => {
                            let p = mesh.positions[u];
                            let c = 4 * k as usize;
                            for (a, value) in [p.x, p.y, p.z, 1.0].into_iter().enumerate() {
                                rhs[(r as usize, c + a)] += value;
                            }
                        }
                        None if row_of[u] < r => triplets.push(faer::sparse::Triplet::new(
                            r as usize,
                            row_of[u] as usize,
                            -1.0,
                        )),
                        None => {}
                    }
                }
            }
            let lap = faer::sparse::SparseColMat::<usize, f64>::try_new_from_triplets(
                rows_us, rows_us, &triplets,
            )
            .map_err(|e| format!("cannot build the Laplacian: {e:?}"))?;
            let llt = lap
                .sp_cholesky(faer::Side::Lower)
                .map_err(|e| format!("the Laplacian is singular: {e:?}"))?;
            use faer::linalg::solvers::Solve;
            llt.solve_in_place(rhs.as_mut());
        }
        // One row per border vertex: its harmonic weights (zero where no part
        // reaches it), then its distance to each centre of the guide spline.
        let stride = (cols + centres.len()).div_ceil(LANES).max(1) * LANES;
        let mut weights = Vec::new();
        let mut final_row = vec![NO_ROW; n];
        for v in 0..n {
            if owner[v].is_some() {
                continue;
            }
            final_row[v] = (weights.len() / stride) as u32;
            let start = weights.len();
            weights.resize(start + stride, 0f32);
            if row_of[v] != NO_ROW {
                for c in 0..cols {
                    weights[start + c] = rhs[(row_of[v] as usize, c)] as f32;
                }
            }
            for (i, c) in centres.iter().enumerate() {
                weights[start + cols + i] = (mesh.positions[v] - c).norm() as f32;
            }
        }
        Ok((
            BorderWeights {
                parts,
                row_of: final_row,
                weights,
                stride,
                fingerprint: fingerprint(mesh, owner, parts, centres),
            },
            warnings,
        ))
    }

    /// The displacement of border vertex `v`: the dot products of its
    /// weight row with the three rows of `deltas` (see [`deform`]), in `f32`
    /// lanes so that they vectorise. `None` for a vertex without a row.
    #[inline]
    fn displacement(&self, v: usize, deltas: &[Vec<f32>; 3]) -> Option<Vector3<f64>> {
        let r = self.row_of[v] as usize;
        if r == NO_ROW as usize {
            return None;
        }
        let row = &self.weights[r * self.stride..(r + 1) * self.stride];
        let mut acc = [[0f32; LANES]; 3];
        for (c, w) in row.chunks_exact(LANES).enumerate() {
            for (a, d) in deltas.iter().enumerate() {
                let d = &d[c * LANES..(c + 1) * LANES];
                for l in 0..LANES {
                    acc[a][l] += w[l] * d[l];
                }
            }
        }
        let sum = |a: &[f32; LANES]| a.iter().map(|x| *x as f64).sum::<f64>();
        Some(Vector3::new(sum(&acc[0]), sum(&acc[1]), sum(&acc[2])))
    }
}

/// Shape modes and their weights scaled by [`Modes::scaled`].
pub(crate) type Shape<'a> = (&'a Modes, &'a [f32]);

/// Moves every vertex: part nodes by their part's map, border nodes by the
/// guide spline (if any) plus the harmonic interpolation of the parts'
/// displacements (less the guide's tangent map at each part), adds the
/// prior's shape (if any), then all through `then` (the pose). Writes
/// `out[v]`; runs in parallel on large meshes.
#[allow(clippy::too_many_arguments)]
pub(crate) fn deform(
    positions: &[Point3<f64>],
    owner: &[Option<u32>],
    border: &BorderWeights,
    maps: &[Affine],
    guide: Option<&Guide>,
    shape: Option<Shape<'_>>,
    (then, out): (&Affine, &mut [Point3<f64>]),
    rigid: Option<(&Affine, &mut [Point3<f64>])>,
) {
    // Row a of the 3 x (4 parts) matrix [A_1 a_1 A_2 a_2 ...], so that a
    // border node's displacement is this matrix times its weight row.
    let mut deltas: [Vec<f32>; 3] = std::array::from_fn(|_| vec![0f32; border.stride]);
    for (k, m) in maps.iter().enumerate().take(border.parts) {
        let (mut a, mut b) = (m.linear - Matrix3::identity(), m.offset);
        if let Some(guide) = guide {
            a -= guide.tangents[k].linear;
            b -= guide.tangents[k].offset;
        }
        for (r, row) in deltas.iter_mut().enumerate() {
            row[4 * k..4 * k + 3].copy_from_slice(&[
                a[(r, 0)] as f32,
                a[(r, 1)] as f32,
                a[(r, 2)] as f32,
            ]);
            row[4 * k + 3] = b[r] as f32;
        }
    }
    let cols = 4 * border.parts;
    if let Some(guide) = guide {
        for (i, w) in guide.weights.iter().enumerate() {
            for (r, row) in deltas.iter_mut().enumerate() {
                row[cols + i] = w[r] as f32;
            }
        }
    }
    let affine = guide.map(|g| g.affine);
    let chunk = 2048;
    let work = |c: usize,
                out: &mut [Point3<f64>],
                rigid_out: Option<(&Affine, &mut [Point3<f64>])>| {
        for (i, o) in out.iter_mut().enumerate() {
            let v = c * chunk + i;
            let x = positions[v];
            let mut moved = match owner[v] {
                Some(k) => maps[k as usize].apply(&x),
                None => {
                    let base = affine.map_or(Vector3::zeros(), |a| a.linear * x.coords + a.offset);
                    x + base
                        + border
                            .displacement(v, &deltas)
                            .unwrap_or_else(Vector3::zeros)
                }
            };
            if let Some((modes, w)) = shape {
                moved += modes.displacement(v, w);
            }
            *o = then.apply(&moved);
        }
        // The rigid mesh in the same pass over the (now cached) positions.
        if let Some((map, r)) = rigid_out {
            for (i, o) in r.iter_mut().enumerate() {
                *o = map.apply(&positions[c * chunk + i]);
            }
        }
    };
    let parallel = positions.len() > 4 * chunk;
    match rigid {
        Some((map, rigid_out)) if parallel => out
            .par_chunks_mut(chunk)
            .zip(rigid_out.par_chunks_mut(chunk))
            .enumerate()
            .for_each(|(c, (o, r))| work(c, o, Some((map, r)))),
        Some((map, rigid_out)) => out
            .chunks_mut(chunk)
            .zip(rigid_out.chunks_mut(chunk))
            .enumerate()
            .for_each(|(c, (o, r))| work(c, o, Some((map, r)))),
        None if parallel => out
            .par_chunks_mut(chunk)
            .enumerate()
            .for_each(|(c, o)| work(c, o, None)),
        None => out
            .chunks_mut(chunk)
            .enumerate()
            .for_each(|(c, o)| work(c, o, None)),
    }
}

/// A spline that carries the border: `d(x) = sum_i weights_i |x - c_i| +
/// affine(x)` over the model's feature nodes `c_i` (weight zero for a
/// feature not marked), and its tangent map at each part's centre.
#[derive(Clone, Debug)]
pub(crate) struct Guide {
    pub(crate) weights: Vec<Vector3<f64>>,
    pub(crate) affine: Affine,
    pub(crate) tangents: Vec<Affine>,
}

/// `map(x_v + sum_k w_k B_kv)` for every vertex: the prior's face, placed.
pub(crate) fn shaped(
    positions: &[Point3<f64>],
    (modes, w): Shape<'_>,
    map: &Affine,
) -> Vec<Point3<f64>> {
    let mut out = vec![Point3::origin(); positions.len()];
    out.par_chunks_mut(2048).enumerate().for_each(|(c, chunk)| {
        for (i, o) in chunk.iter_mut().enumerate() {
            let v = c * 2048 + i;
            *o = map.apply(&(positions[v] + modes.displacement(v, w)));
        }
    });
    out
}

/// `out[v] = map(positions[v])`, in parallel on large meshes.
pub(crate) fn transform(positions: &[Point3<f64>], map: &Affine, out: &mut Vec<Point3<f64>>) {
    out.clear();
    if positions.len() > 8192 {
        positions
            .par_iter()
            .map(|p| map.apply(p))
            .collect_into_vec(out);
    } else {
        out.extend(positions.iter().map(|p| map.apply(p)));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::tests::grid;

    #[test]
    fn one_row_border_is_the_mean_of_its_neighbours() {
        // Two parts on a 7 x 3 grid: columns 0-2 and 4-6; column 3 is the border.
        let mesh = grid(7, 3);
        let owner: Vec<Option<u32>> = (0..21)
            .map(|v| match v % 7 {
                0..=2 => Some(0),
                3 => None,
                _ => Some(1),
            })
            .collect();
        let (border, warnings) = BorderWeights::new(&mesh, &owner, 2, &[]).unwrap();
        assert!(warnings.is_empty());
        let maps = [
            Affine {
                linear: Matrix3::identity() * 1.1,
                offset: Vector3::new(0.0, 1.0, 0.0),
            },
            Affine {
                linear: Matrix3::identity(),
                offset: Vector3::new(0.0, 0.0, 2.0),
            },
        ];
        let mut out = vec![Point3::origin(); 21];
        deform(
            &mesh.positions,
            &owner,
            &border,
            &maps,
            None,
            None,
            (&Affine::IDENTITY, &mut out),
            None,
        );
        // Middle row border vertex 10 = (3, 1): neighbours are (2,1), (4,1), (3,0), (3,2), (2,0), (4,2) in this triangulation.
        let (start, nbr) = adjacency(21, &mesh.triangles);
        for v in [3usize, 10, 17] {
            let ns = &nbr[start[v] as usize..start[v + 1] as usize];
            let mean = ns
                .iter()
                .map(|&u| out[u as usize].coords - mesh.positions[u as usize].coords)
                .sum::<Vector3<f64>>()
                / ns.len() as f64;
            let d = out[v] - mesh.positions[v];
            assert!((d - mean).norm() < 1e-5, "{v}: {d} vs {mean}");
        }
    }

    #[test]
    fn one_common_translation_moves_the_border_with_it() {
        // If every part moves alike, the border moves the same way: no seam.
        let mesh = grid(9, 9);
        let owner: Vec<Option<u32>> = (0..81)
            .map(|v| {
                if v % 9 < 2 {
                    Some(0)
                } else if v % 9 > 6 {
                    Some(1)
                } else {
                    None
                }
            })
            .collect();
        let (border, _) = BorderWeights::new(&mesh, &owner, 2, &[]).unwrap();
        let shift = Affine {
            linear: Matrix3::identity(),
            offset: Vector3::new(1.0, 2.0, 3.0),
        };
        let mut out = vec![Point3::origin(); 81];
        deform(
            &mesh.positions,
            &owner,
            &border,
            &[shift, shift],
            None,
            None,
            (&Affine::IDENTITY, &mut out),
            None,
        );
        for (p, o) in mesh.positions.iter().zip(&out) {
            assert!((shift.apply(p) - o).norm() < 1e-5, "{p} -> {o}");
        }
        // (An affine map with a linear part is not reproduced exactly: the
        // displacement's zero normal derivative at the mesh's open boundary
        // bends it. For the face that boundary is far from the parts.)
    }

    #[test]
    fn loose_pieces_stay_rigid() {
        let mut mesh = grid(3, 3);
        mesh.positions.push(Point3::new(10.0, 0.0, 0.0));
        mesh.positions.push(Point3::new(11.0, 0.0, 0.0));
        mesh.positions.push(Point3::new(10.0, 1.0, 0.0));
        mesh.triangles.push([9, 10, 11]);
        let owner: Vec<Option<u32>> = (0..12).map(|v| (v < 3).then_some(0)).collect();
        let (border, warnings) = BorderWeights::new(&mesh, &owner, 1, &[]).unwrap();
        assert_eq!(warnings.len(), 1);
        let m = Affine {
            linear: Matrix3::identity(),
            offset: Vector3::new(0.0, 0.0, 1.0),
        };
        let mut out = vec![Point3::origin(); 12];
        deform(
            &mesh.positions,
            &owner,
            &border,
            &[m],
            None,
            None,
            (&Affine::IDENTITY, &mut out),
            None,
        );
        assert_eq!(out[10], mesh.positions[10]);
        assert!(
            (out[5].z - 1.0).abs() < 1e-6,
            "the grid's border follows the part: {}",
            out[5]
        );
    }
}
