//! Part layouts: which vertices each face part moves, computed from the
//! part's feature nodes by geodesic (edge-path) distance on the mesh.
use std::cmp::Reverse;
use std::collections::BinaryHeap;

use crate::border::adjacency;
use crate::model::{Feature, Mesh, PartDef};

/// A face part named by its feature nodes only.
#[derive(Clone, Debug, PartialEq)]
pub struct PartSpec {
    /// Part name.
    pub name: String,
    /// Feature names (at least three).
    pub features: Vec<String>,
}

/// How the mesh is divided between parts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Layout {
    /// The paper's: parts tile the whole mesh (each vertex goes to the part
    /// with the nearest feature node) and one row of vertices between two
    /// parts is left as border nodes.
    Paper,
    /// Each part moves only the vertices within `radius` (model units,
    /// along the mesh) of its own feature nodes; everything else is border,
    /// filled by harmonic interpolation. Measured better on faces: a part's
    /// transform does not reach regions its features say nothing about.
    Local {
        /// Reach of a part around its feature nodes.
        radius: f64,
    },
}

impl Layout {
    /// The same layout for a mesh whose unit is `factor` times smaller
    /// (a radius in cm becomes `10 x` that in mm: `scaled(10.0)`).
    pub fn scaled(self, factor: f64) -> Layout {
        match self {
            Layout::Paper => Layout::Paper,
            Layout::Local { radius } => Layout::Local {
                radius: radius * factor,
            },
        }
    }
}

/// Assigns vertices to parts. Feature names that are not in `features` are
/// ignored here (the model's validation reports them).
pub fn layout_parts(
    mesh: &Mesh,
    features: &[Feature],
    specs: &[PartSpec],
    layout: Layout,
) -> Vec<PartDef> {
    let n = mesh.positions.len();
    let (start, nbr) = adjacency(n, &mesh.triangles);
    // Multi-source Dijkstra from every part's feature nodes at once.
    let mut best = vec![(f64::INFINITY, u32::MAX); n];
    let mut heap = BinaryHeap::new();
    for (k, spec) in specs.iter().enumerate() {
        for name in &spec.features {
            if let Some(f) = features.iter().find(|f| &f.name == name) {
                let v = f.vertex as usize;
                if v < n {
                    best[v] = (0.0, k as u32);
                    heap.push((Reverse(Ordered(0.0)), v, k as u32));
                }
            }
        }
    }
    let limit = match layout {
        Layout::Paper => f64::INFINITY,
        Layout::Local { radius } => radius,
    };
    while let Some((Reverse(Ordered(d)), v, k)) = heap.pop() {
        if d > best[v].0 || best[v].1 != k {
            continue;
        }
        for &u in &nbr[start[v] as usize..start[v + 1] as usize] {
            let u = u as usize;
            let du = d + (mesh.positions[u] - mesh.positions[v]).norm();
            if du < best[u].0 && du <= limit {
                best[u] = (du, k);
                heap.push((Reverse(Ordered(du)), u, k));
            }
        }
    }
    let mut owner: Vec<Option<u32>> = best
        .iter()
        .map(|&(d, k)| d.is_finite().then_some(k))
        .collect();
    if layout == Layout::Paper {
        // One row of border nodes: the vertices on the lower-numbered side of
        // every edge between two parts, feature nodes excepted.
        let is_feature: Vec<bool> = (0..n)
            .map(|v| features.iter().any(|f| f.vertex as usize == v))
            .collect();
        let mut border = vec![false; n];
        for v in 0..n {
            for &u in &nbr[start[v] as usize..start[v + 1] as usize] {
                let u = u as usize;
                if let (Some(a), Some(b)) = (owner[v], owner[u])
                    && a < b
                    && !is_feature[v]
                {
                    border[v] = true;
                }
            }
        }
        for v in 0..n {
            if border[v] {
                owner[v] = None;
            }
        }
    }
    specs
        .iter()
        .enumerate()
        .map(|(k, spec)| PartDef {
            name: spec.name.clone(),
            features: spec.features.clone(),
            vertices: (0..n as u32)
                .filter(|&v| owner[v as usize] == Some(k as u32))
                .collect(),
        })
        .collect()
}

#[derive(Clone, Copy, PartialEq)]
struct Ordered(f64);
impl PartialOrd for Ordered {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}
impl Eq for Ordered {}
impl Ord for Ordered {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&other.0)
    }
}

/// The default layout for a head measured in cm: parts reach 1 cm (measured
/// best on synthetic people: docs/accuracy.md).
pub const DEFAULT_LAYOUT_IN_CM: Layout = Layout::Local { radius: 1.0 };

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Side, tests::grid};

    fn features() -> Vec<Feature> {
        [("a", 0), ("b", 1), ("c", 10), ("d", 8), ("e", 9), ("g", 19)]
            .iter()
            .map(|(n, v)| Feature {
                name: n.to_string(),
                vertex: *v,
                side: Side::Mid,
                seen_in: Default::default(),
            })
            .collect()
    }

    fn specs() -> Vec<PartSpec> {
        vec![
            PartSpec {
                name: "left".into(),
                features: vec!["a".into(), "b".into(), "c".into()],
            },
            PartSpec {
                name: "right".into(),
                features: vec!["d".into(), "e".into(), "g".into()],
            },
        ]
    }

    #[test]
    fn paper_layout_tiles_with_one_border_row() {
        let mesh = grid(10, 10);
        let parts = layout_parts(&mesh, &features(), &specs(), Layout::Paper);
        let assigned: usize = parts.iter().map(|p| p.vertices.len()).sum();
        let border = 100 - assigned;
        assert!(
            (10..=20).contains(&border),
            "one row of ~10 border nodes, got {border}"
        );
        assert!(parts.iter().all(|p| !p.vertices.is_empty()));
    }

    #[test]
    fn local_layout_stops_at_the_radius() {
        let mesh = grid(10, 10);
        let parts = layout_parts(&mesh, &features(), &specs(), Layout::Local { radius: 2.0 });
        for v in &parts[0].vertices {
            let p = mesh.positions[*v as usize];
            let d = [0u32, 1, 10]
                .iter()
                .map(|&f| (mesh.positions[f as usize] - p).norm())
                .fold(f64::INFINITY, f64::min);
            assert!(d <= 2.0 + 1e-9);
        }
        assert!(parts[0].vertices.len() < 20);
    }
}
