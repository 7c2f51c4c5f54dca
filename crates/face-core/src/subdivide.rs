//! Uniform subdivision: each triangle split into `n * n` triangles, with the
//! points on shared edges shared. The original vertices keep their indices
//! (new ones follow), so a model definition stays valid on the dense mesh.
use std::collections::HashMap;

use nalgebra::Point3;

use crate::model::Mesh;

/// Splits every triangle of `mesh` into `n * n` (UVs are dropped).
pub fn subdivide(mesh: &Mesh, n: u32) -> Mesh {
    let n = n.max(1);
    let mut positions = mesh.positions.clone();
    let mut edges: HashMap<(u32, u32), u32> = HashMap::new();
    let mut triangles = Vec::with_capacity(mesh.triangles.len() * (n * n) as usize);
    let lerp = |a: Point3<f64>, b: Point3<f64>, t: f64| a + (b - a) * t;
    for t in &mesh.triangles {
        let [a, b, c] = *t;
        let (pa, pb, pc) = (
            mesh.positions[a as usize],
            mesh.positions[b as usize],
            mesh.positions[c as usize],
        );
        // Point k (1..n) of edge u -> v, shared with the neighbour that walks it v -> u.
        let mut edge_point = |u: u32, v: u32, k: u32, positions: &mut Vec<Point3<f64>>| -> u32 {
            let (lo, hi, kk) = if u < v { (u, v, k) } else { (v, u, n - k) };
            let start = *edges.entry((lo, hi)).or_insert_with(|| {
                let s = positions.len() as u32;
                let (p, q) = (mesh.positions[lo as usize], mesh.positions[hi as usize]);
                for j in 1..n {
                    positions.push(lerp(p, q, j as f64 / n as f64));
                }
                s
            });
            start + kk - 1
        };
        // Grid point (i, j): A + i/n (B - A) + j/n (C - A).
        let mut grid = vec![0u32; ((n + 1) * (n + 1)) as usize];
        let at = |i: u32, j: u32| (i * (n + 1) + j) as usize;
        for i in 0..=n {
            for j in 0..=n - i {
                let id = match (i, j) {
                    (0, 0) => a,
                    (i, 0) if i == n => b,
                    (0, j) if j == n => c,
                    (i, 0) => edge_point(a, b, i, &mut positions),
                    (0, j) => edge_point(a, c, j, &mut positions),
                    (i, j) if i + j == n => edge_point(b, c, j, &mut positions),
                    (i, j) => {
                        positions.push(
                            pa + (pb - pa) * (i as f64 / n as f64)
                                + (pc - pa) * (j as f64 / n as f64),
                        );
                        positions.len() as u32 - 1
                    }
                };
                grid[at(i, j)] = id;
            }
        }
        for i in 0..n {
            for j in 0..n - i {
                triangles.push([grid[at(i, j)], grid[at(i + 1, j)], grid[at(i, j + 1)]]);
                if i + j + 2 <= n {
                    triangles.push([
                        grid[at(i + 1, j)],
                        grid[at(i + 1, j + 1)],
                        grid[at(i, j + 1)],
                    ]);
                }
            }
        }
    }
    Mesh {
        positions,
        triangles,
        uvs: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_and_shared_edges() {
        let mesh = crate::model::tests::grid(3, 3); // 9 vertices, 16 edges, 8 triangles
        for n in 1..5u32 {
            let d = subdivide(&mesh, n);
            assert_eq!(d.triangles.len(), 8 * (n * n) as usize);
            // V = 9 + 16 (n - 1) + 8 (n - 1)(n - 2) / 2
            assert_eq!(
                d.positions.len() as u32,
                9 + 16 * (n - 1) + 8 * (n - 1) * n.saturating_sub(2) / 2
            );
            assert_eq!(&d.positions[..9], &mesh.positions[..]);
            // Still flat and inside the square.
            assert!(
                d.positions
                    .iter()
                    .all(|p| p.z == 0.0 && p.x >= 0.0 && p.x <= 2.0)
            );
        }
    }
}
