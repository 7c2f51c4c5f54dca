//! Distance from points to a triangle surface, through a uniform grid of
//! triangle buckets (exact: the search grows ring by ring until no closer
//! triangle can exist).
use std::collections::HashMap;

use nalgebra::{Point3, Vector3};

/// A triangle mesh prepared for closest-point queries.
pub struct SurfaceIndex {
    positions: Vec<Point3<f64>>,
    triangles: Vec<[u32; 3]>,
    cell: f64,
    origin: Point3<f64>,
    buckets: HashMap<[i32; 3], Vec<u32>>,
    max_ring: i32,
}

impl SurfaceIndex {
    /// Buckets the triangles; cells are twice the mean edge length.
    pub fn new(positions: &[Point3<f64>], triangles: &[[u32; 3]]) -> SurfaceIndex {
        let mean_edge = triangles
            .iter()
            .map(|t| (positions[t[0] as usize] - positions[t[1] as usize]).norm())
            .sum::<f64>()
            / triangles.len().max(1) as f64;
        let cell = (2.0 * mean_edge).max(1e-9);
        let origin = positions
            .iter()
            .fold(Point3::new(f64::MAX, f64::MAX, f64::MAX), |m, p| m.inf(p));
        let key = |p: &Point3<f64>| {
            let c = (p - origin) / cell;
            [c.x.floor() as i32, c.y.floor() as i32, c.z.floor() as i32]
        };
        let mut buckets: HashMap<[i32; 3], Vec<u32>> = HashMap::new();
        let mut extent = 0;
        for (i, t) in triangles.iter().enumerate() {
            let ps = t.map(|v| positions[v as usize]);
            let (lo, hi) = (
                key(&ps[0].inf(&ps[1]).inf(&ps[2])),
                key(&ps[0].sup(&ps[1]).sup(&ps[2])),
            );
            for x in lo[0]..=hi[0] {
                for y in lo[1]..=hi[1] {
                    for z in lo[2]..=hi[2] {
                        buckets.entry([x, y, z]).or_default().push(i as u32);
                        extent = extent.max(x).max(y).max(z);
                    }
                }
            }
        }
        SurfaceIndex {
            positions: positions.to_vec(),
            triangles: triangles.to_vec(),
            cell,
            origin,
            buckets,
            max_ring: extent + 2,
        }
    }

    /// Distance from `p` to the closest point of the surface.
    pub fn distance(&self, p: &Point3<f64>) -> f64 {
        self.closest(p)
            .map_or(f64::INFINITY, |(_, q)| (q - p).norm())
    }

    /// The closest point of the surface to `p` and the triangle that holds
    /// it (`None` for an empty surface).
    pub fn closest(&self, p: &Point3<f64>) -> Option<(u32, Point3<f64>)> {
        let c = (p - self.origin) / self.cell;
        let centre = [c.x.floor() as i32, c.y.floor() as i32, c.z.floor() as i32];
        let mut best: Option<(f64, u32, Point3<f64>)> = None;
        let far = centre.iter().map(|c| c.abs()).max().unwrap_or(0);
        for ring in 0..=self.max_ring + far {
            for x in -ring..=ring {
                for y in -ring..=ring {
                    for z in -ring..=ring {
                        if x.abs().max(y.abs()).max(z.abs()) != ring {
                            continue;
                        }
                        let Some(list) =
                            self.buckets
                                .get(&[centre[0] + x, centre[1] + y, centre[2] + z])
                        else {
                            continue;
                        };
                        for &t in list {
                            let tri =
                                self.triangles[t as usize].map(|v| self.positions[v as usize]);
                            let q = closest_on_triangle(p, &tri);
                            let d = (q - p).norm();
                            if best.is_none_or(|b| d < b.0) {
                                best = Some((d, t, q));
                            }
                        }
                    }
                }
            }
            // Every triangle not yet seen lies at least `ring` cells away.
            if best.is_some_and(|b| b.0 <= ring as f64 * self.cell) {
                break;
            }
        }
        best.map(|(_, t, q)| (t, q))
    }
}

/// The closest point of triangle `t` to `p` (Ericson, Real-Time Collision
/// Detection, 5.1.5).
pub fn closest_on_triangle(p: &Point3<f64>, t: &[Point3<f64>; 3]) -> Point3<f64> {
    let (a, b, c) = (t[0], t[1], t[2]);
    let (ab, ac, ap): (Vector3<f64>, Vector3<f64>, Vector3<f64>) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(&ap), ac.dot(&ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(&bp), ac.dot(&bp));
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(&cp), ac.dot(&cp));
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = 1.0 / (va + vb + vc);
    a + ab * (vb * denom) + ac * (vc * denom)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_search_matches_brute_force() {
        let mesh = crate::model::tests::grid(12, 9);
        let mut positions = mesh.positions.clone();
        for (i, p) in positions.iter_mut().enumerate() {
            p.z = ((i * 7919) % 13) as f64 * 0.1;
        }
        let index = SurfaceIndex::new(&positions, &mesh.triangles);
        let mut seed = 1u64;
        for _ in 0..200 {
            let mut r = || {
                seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
                (seed >> 11) as f64 / (1u64 << 53) as f64
            };
            let p = Point3::new(r() * 16.0 - 2.0, r() * 12.0 - 2.0, r() * 6.0 - 3.0);
            let brute = mesh
                .triangles
                .iter()
                .map(|t| (closest_on_triangle(&p, &t.map(|v| positions[v as usize])) - p).norm())
                .fold(f64::INFINITY, f64::min);
            assert!((index.distance(&p) - brute).abs() < 1e-12);
        }
    }
}
