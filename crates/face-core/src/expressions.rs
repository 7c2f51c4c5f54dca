//! Expressions: named per-vertex offsets from the neutral generic head (the
//! shipped head's are ICT-FaceKit's 53, named as ARKit's blendshapes), and
//! how they are carried onto an adapted person.
//!
//! Three ways of carrying an offset `E_v` onto the adapted head `b`, in the
//! model's orientation:
//! - [`Transfer::Copy`] (the default): the offset as the model defines it,
//!   in the adapted head's units. A morphable model such as ICT-FaceKit
//!   builds a person's expression so: identity plus the same offsets.
//! - [`Transfer::Local`]: at each vertex, the mean of its triangles'
//!   deformation gradients from the generic head to the adapted one (the
//!   adaptation's local linear map: the rigid scale, each part's stretch)
//!   applied to the offset, `d_v = A_v E_v`.
//! - [`Transfer::Gradient`], deformation transfer (Sumner & Popovic,
//!   "Deformation transfer for triangle meshes", 2004): each triangle's
//!   gradient from the neutral generic head to the expression, applied to
//!   the adapted triangle's edges; the offsets that best give those edges,
//!   by least squares over every edge of every triangle, with the vertices
//!   that the expression does not move held still (a sparse Cholesky
//!   factorisation per expression, over the vertices it moves).
//!
//! A triangle's gradient is `T = V' V^-1`, where `V` holds its two edges and
//! its normal scaled by `1 / sqrt(|normal|)`. On the generic head itself all
//! three give back the expressions exactly. On truth-known people the copy
//! is measured best, the gradients second and the local map last
//! (docs/accuracy.md).
use nalgebra::{Matrix3, Point3, Vector3};
use rayon::prelude::*;

use crate::model::Mesh;
use crate::modes::Modes;

/// A model's expressions: a name per offset mode.
#[derive(Clone, Debug, PartialEq)]
pub struct Expressions {
    names: Vec<String>,
    offsets: Modes,
}

/// What is wrong with a set of expressions.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ExpressionsError {
    /// The names do not match the offsets one to one.
    #[error("{names} names for {offsets} expressions")]
    Count {
        /// Names given.
        names: usize,
        /// Offsets in the file.
        offsets: usize,
    },
    /// A name is empty, or given twice.
    #[error("expression name {} is empty or given twice", crate::io::quoted(.0))]
    Name(String),
}

impl Expressions {
    /// Names `offsets` in order.
    pub fn new(names: Vec<String>, offsets: Modes) -> Result<Expressions, ExpressionsError> {
        if names.len() != offsets.count() {
            return Err(ExpressionsError::Count {
                names: names.len(),
                offsets: offsets.count(),
            });
        }
        let mut seen = std::collections::BTreeSet::new();
        if let Some(bad) = names.iter().find(|n| n.is_empty() || !seen.insert(*n)) {
            return Err(ExpressionsError::Name(bad.clone()));
        }
        Ok(Expressions { names, offsets })
    }

    /// The names, in order.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The offsets, as modes (model units).
    pub fn offsets(&self) -> &Modes {
        &self.offsets
    }

    /// Number of expressions.
    pub fn len(&self) -> usize {
        self.names.len()
    }

    /// Whether there is none (never, for a built set).
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    /// Expression `k`'s offset at every vertex.
    pub fn offset(&self, k: usize) -> Vec<Vector3<f64>> {
        (0..self.offsets.vertices())
            .map(|v| self.offsets.offset(k, v))
            .collect()
    }
}

/// How expressions are carried onto an adapted head.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Transfer {
    /// The offsets as the model defines them (measured best).
    #[default]
    Copy,
    /// Each offset through the adaptation's local linear map at its vertex.
    Local,
    /// Deformation transfer: each triangle's expression gradient on the
    /// adapted triangle, solved for the offsets.
    Gradient,
}

impl Transfer {
    /// Its name in the CLI and the report: `copy`, `local`, `gradient`.
    pub fn name(self) -> &'static str {
        match self {
            Transfer::Copy => "copy",
            Transfer::Local => "local",
            Transfer::Gradient => "gradient",
        }
    }
}

/// Expressions carried onto one adapted head.
#[derive(Clone, Debug, PartialEq)]
pub struct Carried {
    /// The names, in order.
    pub names: Vec<String>,
    /// Per expression, an offset per vertex, in the adapted head's frame
    /// and units.
    pub offsets: Vec<Vec<Vector3<f64>>>,
}

impl Carried {
    /// `positions` with the expressions at `weights` (missing weights are
    /// zero).
    pub fn apply(&self, positions: &[Point3<f64>], weights: &[f32]) -> Vec<Point3<f64>> {
        let mut out = positions.to_vec();
        for (offsets, &w) in self.offsets.iter().zip(weights) {
            if w != 0.0 {
                for (p, d) in out.iter_mut().zip(offsets) {
                    *p += d * w as f64;
                }
            }
        }
        out
    }

    /// The offsets turned by `rotation` and scaled by `scale` (to another
    /// frame or unit).
    pub fn transformed(&self, rotation: &Matrix3<f64>, scale: f64) -> Carried {
        let m = rotation * scale;
        Carried {
            names: self.names.clone(),
            offsets: self
                .offsets
                .iter()
                .map(|o| o.iter().map(|d| m * d).collect())
                .collect(),
        }
    }
}

/// `generic`'s expressions carried onto `adapted`: its mesh moved, in the
/// model's orientation ([`crate::adapt::Adaptation::to_model_frame`]), with
/// `units` of `adapted` per model unit (what a copy is scaled by).
pub fn transfer(
    generic: &Mesh,
    expressions: &Expressions,
    adapted: &[Point3<f64>],
    units: f64,
    how: Transfer,
) -> Carried {
    let offsets: Vec<Vec<Vector3<f64>>> = (0..expressions.len())
        .into_par_iter()
        .map(|k| expressions.offset(k))
        .collect();
    let (p, t) = (&generic.positions, &generic.triangles);
    let offsets = match how {
        Transfer::Copy => offsets
            .into_iter()
            .map(|o| o.into_iter().map(|d| d * units).collect())
            .collect(),
        Transfer::Local => local(p, t, adapted, &offsets),
        Transfer::Gradient => gradient(p, t, adapted, &offsets),
    };
    Carried {
        names: expressions.names.clone(),
        offsets,
    }
}

/// A triangle's frame: its two edges from the first corner and its normal
/// scaled by `1 / sqrt(|normal|)`, so that the frame scales as the triangle.
fn frame(p: &[Point3<f64>], t: &[u32; 3]) -> Matrix3<f64> {
    let [a, b, c] = t.map(|i| p[i as usize]);
    let (e1, e2) = (b - a, c - a);
    let n = e1.cross(&e2);
    let len = n.norm();
    let n = if len > 0.0 { n / len.sqrt() } else { n };
    Matrix3::from_columns(&[e1, e2, n])
}

/// The generic head's triangle frames, inverted once (`None`: degenerate).
fn inverse_frames(generic: &[Point3<f64>], triangles: &[[u32; 3]]) -> Vec<Option<Matrix3<f64>>> {
    triangles
        .iter()
        .map(|t| frame(generic, t).try_inverse())
        .collect()
}

/// The gradient taking a generic triangle (its frame inverted: `inverse`)
/// to triangle `t` of `to` (identity where the generic one is degenerate).
fn gradient_of(inverse: &Option<Matrix3<f64>>, to: &[Point3<f64>], t: &[u32; 3]) -> Matrix3<f64> {
    inverse.map_or(Matrix3::identity(), |inv| frame(to, t) * inv)
}

/// Each vertex's local linear map from the generic head to `adapted`: the
/// mean gradient of its triangles.
fn local_maps(
    inverse: &[Option<Matrix3<f64>>],
    triangles: &[[u32; 3]],
    adapted: &[Point3<f64>],
) -> Vec<Matrix3<f64>> {
    let n = adapted.len();
    let mut sum = vec![Matrix3::zeros(); n];
    let mut count = vec![0u32; n];
    for (t, inv) in triangles.iter().zip(inverse) {
        let g = gradient_of(inv, adapted, t);
        for &v in t {
            sum[v as usize] += g;
            count[v as usize] += 1;
        }
    }
    sum.iter()
        .zip(&count)
        .map(|(s, &c)| match c {
            0 => Matrix3::identity(),
            c => s / c as f64,
        })
        .collect()
}

fn local(
    generic: &[Point3<f64>],
    triangles: &[[u32; 3]],
    adapted: &[Point3<f64>],
    offsets: &[Vec<Vector3<f64>>],
) -> Vec<Vec<Vector3<f64>>> {
    let map = local_maps(&inverse_frames(generic, triangles), triangles, adapted);
    offsets.par_iter().map(|e| through(&map, e)).collect()
}

/// The offsets `e`, each through its vertex's local map.
fn through(map: &[Matrix3<f64>], e: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
    e.iter().zip(map).map(|(e, a)| a * e).collect()
}

fn gradient(
    generic: &[Point3<f64>],
    triangles: &[[u32; 3]],
    adapted: &[Point3<f64>],
    offsets: &[Vec<Vector3<f64>>],
) -> Vec<Vec<Vector3<f64>>> {
    let inverse = inverse_frames(generic, triangles);
    let (start, neighbours) = crate::border::adjacency(generic.len(), triangles);
    let around = |v: usize| &neighbours[start[v] as usize..start[v + 1] as usize];
    let map = std::sync::OnceLock::new();
    offsets
        .par_iter()
        .map(|e| {
            let head = Heads {
                generic,
                inverse: &inverse,
                triangles,
                adapted,
            };
            head.transfer(e, &around).unwrap_or_else(|| {
                // A part of the mesh that the expression moves whole (an
                // island with no held vertex to stand on) has no gradient
                // solution: the local map carries it.
                through(
                    map.get_or_init(|| local_maps(&inverse, triangles, adapted)),
                    e,
                )
            })
        })
        .collect()
}

/// The two heads a deformation transfer reads.
struct Heads<'a> {
    generic: &'a [Point3<f64>],
    inverse: &'a [Option<Matrix3<f64>>],
    triangles: &'a [[u32; 3]],
    adapted: &'a [Point3<f64>],
}

impl Heads<'_> {
    /// Deformation transfer of one expression `e`: the vertices it moves
    /// are solved for, those it does not hold still. `None` where a
    /// connected set of moved vertices touches no held one (or the solve
    /// fails).
    fn transfer<'n>(
        &self,
        e: &[Vector3<f64>],
        around: &impl Fn(usize) -> &'n [u32],
    ) -> Option<Vec<Vector3<f64>>> {
        let n = self.generic.len();
        const HELD: usize = usize::MAX;
        let mut row_of = vec![HELD; n];
        let mut rows = 0;
        for v in 0..n {
            if e[v] != Vector3::zeros() {
                row_of[v] = rows;
                rows += 1;
            }
        }
        let mut out = vec![Vector3::zeros(); n];
        if rows == 0 {
            return Some(out);
        }
        if !every_island_is_held(&row_of, HELD, around) {
            return None;
        }
        let moved: Vec<Point3<f64>> = self.generic.iter().zip(e).map(|(p, d)| p + d).collect();
        // Each triangle's three edges, each counted once per triangle: the
        // normal matrix is a graph Laplacian over the moved vertices.
        let mut diagonal = vec![0.0; rows];
        let mut triplets = Vec::new();
        let mut rhs = faer::Mat::<f64>::zeros(rows, 3);
        for (t, inv) in self.triangles.iter().zip(self.inverse) {
            if t.iter().all(|&v| row_of[v as usize] == HELD) {
                continue;
            }
            let s = gradient_of(inv, &moved, t) - Matrix3::identity();
            for (p, q) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                let (rp, rq) = (row_of[p as usize], row_of[q as usize]);
                let g = s * (self.adapted[p as usize] - self.adapted[q as usize]);
                for (r, sign) in [(rp, 1.0), (rq, -1.0)] {
                    if r != HELD {
                        diagonal[r] += 1.0;
                        for a in 0..3 {
                            rhs[(r, a)] += sign * g[a];
                        }
                    }
                }
                if rp != HELD && rq != HELD {
                    triplets.push(faer::sparse::Triplet::new(rp.max(rq), rp.min(rq), -1.0));
                }
            }
        }
        triplets.extend(
            diagonal
                .iter()
                .enumerate()
                .map(|(r, &d)| faer::sparse::Triplet::new(r, r, d)),
        );
        let lap =
            faer::sparse::SparseColMat::<usize, f64>::try_new_from_triplets(rows, rows, &triplets)
                .ok()?;
        let factor = lap.sp_cholesky(faer::Side::Lower).ok()?;
        use faer::linalg::solvers::Solve;
        factor.solve_in_place(rhs.as_mut());
        for v in 0..n {
            let r = row_of[v];
            if r != HELD {
                out[v] = Vector3::new(rhs[(r, 0)], rhs[(r, 1)], rhs[(r, 2)]);
            }
        }
        Some(out)
    }
}

/// Whether every connected set of free vertices (`row_of` not `held`)
/// has a held neighbour to stand on.
fn every_island_is_held<'n>(
    row_of: &[usize],
    held: usize,
    around: &impl Fn(usize) -> &'n [u32],
) -> bool {
    let mut seen = vec![false; row_of.len()];
    for v in 0..row_of.len() {
        if row_of[v] == held || seen[v] {
            continue;
        }
        let (mut stack, mut touches) = (vec![v], false);
        seen[v] = true;
        while let Some(u) = stack.pop() {
            for &w in around(u) {
                let w = w as usize;
                if row_of[w] == held {
                    touches = true;
                } else if !seen[w] {
                    seen[w] = true;
                    stack.push(w);
                }
            }
        }
        if !touches {
            return false;
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::tests::grid;

    /// A bump in the grid's middle, zero at its edge.
    fn bump(p: &[Point3<f64>]) -> Expressions {
        let data: Vec<f32> = p
            .iter()
            .flat_map(|q| {
                let r2 = (q.x - 4.0).powi(2) + (q.y - 4.0).powi(2);
                let h = if r2 < 9.0 {
                    (9.0 - r2) as f32 * 0.1
                } else {
                    0.0
                };
                [0.02 * h, 0.0, h]
            })
            .collect();
        let modes = Modes::from_mode_major(1, p.len(), &data).unwrap();
        Expressions::new(vec!["bump".into()], modes).unwrap()
    }

    #[test]
    fn on_the_generic_head_all_give_the_expression_back() {
        let mesh = grid(9, 9);
        let e = bump(&mesh.positions);
        for how in [Transfer::Copy, Transfer::Local, Transfer::Gradient] {
            let d = transfer(&mesh, &e, &mesh.positions, 1.0, how);
            assert_eq!(d.names, ["bump"]);
            for (v, want) in e.offset(0).iter().enumerate() {
                assert!((d.offsets[0][v] - want).norm() < 1e-9, "{how:?} {v}");
            }
        }
        // Applied at half weight: half the offset.
        let d = transfer(&mesh, &e, &mesh.positions, 1.0, Transfer::Copy);
        let half = d.apply(&mesh.positions, &[0.5]);
        let v = 4 * 9 + 4;
        assert!((half[v] - mesh.positions[v] - e.offset(0)[v] * 0.5).norm() < 1e-12);
    }

    #[test]
    fn a_head_twice_the_size_gets_offsets_twice_as_long() {
        let mesh = grid(9, 9);
        let e = bump(&mesh.positions);
        let big: Vec<_> = mesh
            .positions
            .iter()
            .map(|q| Point3::from(2.0 * q.coords))
            .collect();
        for how in [Transfer::Copy, Transfer::Local, Transfer::Gradient] {
            // The copy is told the size; the others see it.
            let d = transfer(&mesh, &e, &big, 2.0, how);
            for (v, want) in e.offset(0).iter().enumerate() {
                assert!((d.offsets[0][v] - 2.0 * want).norm() < 1e-9, "{how:?} {v}");
            }
        }
        // The local map turns with the head (the gradient method needs the
        // head in the model's orientation).
        let turn = nalgebra::Rotation3::from_euler_angles(0.3, -0.2, 0.5);
        let turned: Vec<_> = big.iter().map(|q| turn * q).collect();
        let d = transfer(&mesh, &e, &turned, 1.0, Transfer::Local);
        for (v, want) in e.offset(0).iter().enumerate() {
            assert!((d.offsets[0][v] - turn * (2.0 * want)).norm() < 1e-9, "{v}");
        }
    }

    #[test]
    fn an_island_the_expression_moves_whole_is_carried_by_the_local_map() {
        // Two grids: the bump on the first, the second (an eyeball, say)
        // moved whole.
        let a = grid(9, 9);
        let b = grid(3, 3);
        let shift = Vector3::new(20.0, 0.0, 0.0);
        let mut mesh = a.clone();
        let base = a.positions.len() as u32;
        mesh.positions.extend(b.positions.iter().map(|p| p + shift));
        mesh.triangles
            .extend(b.triangles.iter().map(|t| t.map(|i| i + base)));
        let bump = bump(&a.positions);
        let mut data: Vec<f32> = bump
            .offset(0)
            .iter()
            .flat_map(|d| [d.x as f32, d.y as f32, d.z as f32])
            .collect();
        data.extend((0..b.positions.len()).flat_map(|_| [0.0, 0.5, 0.0]));
        let modes = Modes::from_mode_major(1, mesh.positions.len(), &data).unwrap();
        let e = Expressions::new(vec!["both".into()], modes).unwrap();
        let big: Vec<_> = mesh
            .positions
            .iter()
            .map(|q| Point3::from(2.0 * q.coords))
            .collect();
        let d = transfer(&mesh, &e, &big, 1.0, Transfer::Gradient);
        for (v, want) in e.offset(0).iter().enumerate() {
            assert!((d.offsets[0][v] - 2.0 * want).norm() < 1e-9, "{v}");
        }
    }

    #[test]
    fn names_must_match_the_offsets() {
        let p = grid(3, 3).positions;
        let modes = Modes::from_mode_major(1, p.len(), &[0.5; 27]).unwrap();
        assert!(matches!(
            Expressions::new(vec![], modes.clone()),
            Err(ExpressionsError::Count { .. })
        ));
        let two = Modes::from_mode_major(2, p.len(), &[0.5; 54]).unwrap();
        assert!(matches!(
            Expressions::new(vec!["a".into(), "a".into()], two),
            Err(ExpressionsError::Name(_))
        ));
        assert!(Expressions::new(vec!["a".into()], modes).is_ok());
    }
}
