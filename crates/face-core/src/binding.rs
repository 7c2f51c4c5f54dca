//! Dense meshes bound to the model: each vertex of a dense mesh (a
//! subdivision, a scan) is tied to the closest triangle of the model's mesh
//! by barycentric coordinates and a signed offset along that triangle's
//! normal. After an adaptation the dense mesh follows the adapted model at
//! the cost of a gather per vertex, so a million-vertex head adapts in a few
//! milliseconds. For a subdivision of the model (points on its triangles)
//! the offsets are zero and the result is exactly the subdivision of the
//! adapted model.
use nalgebra::{Point3, Vector3};
use rayon::prelude::*;

use crate::model::Mesh;
use crate::surface::SurfaceIndex;

/// The binding of a dense mesh's vertices to a model mesh.
#[derive(Clone, Debug)]
pub struct Binding {
    /// Per dense vertex: the model triangle, barycentric weights and the
    /// offset along the triangle's unit normal (model units, model frame).
    ties: Vec<(u32, [f32; 3], f32)>,
}

impl Binding {
    /// Binds `dense` (model frame) to the closest points of `model`.
    pub fn new(model: &Mesh, dense: &[Point3<f64>]) -> Binding {
        let index = SurfaceIndex::new(&model.positions, &model.triangles);
        let ties = dense
            .par_iter()
            .map(|p| {
                let Some((t, q)) = index.closest(p) else {
                    return (0, [1.0, 0.0, 0.0], 0.0);
                };
                let tri = model.triangles[t as usize].map(|v| model.positions[v as usize]);
                let b = barycentric(&q, &tri);
                let n = unit_normal(&tri);
                (t, b.map(|w| w as f32), (p - q).dot(&n) as f32)
            })
            .collect();
        Binding { ties }
    }

    /// Number of bound vertices.
    pub fn len(&self) -> usize {
        self.ties.len()
    }

    /// Whether no vertex is bound.
    pub fn is_empty(&self) -> bool {
        self.ties.is_empty()
    }

    /// The dense vertices following `vertices`, the model mesh's vertices
    /// after an adaptation (rigid or final, any frame). `offset_scale`
    /// converts the normal offsets (model units) to the frame of `vertices`:
    /// the pose's scale for the rig frame (`Adaptation::rigid.pose.scale`).
    pub fn apply(
        &self,
        model: &Mesh,
        vertices: &[Point3<f64>],
        offset_scale: f64,
        out: &mut Vec<Point3<f64>>,
    ) {
        let with_offset = self.ties.iter().any(|t| t.2 != 0.0);
        let normals: Vec<Vector3<f64>> = if with_offset {
            model
                .triangles
                .iter()
                .map(|t| unit_normal(&t.map(|v| vertices[v as usize])))
                .collect()
        } else {
            Vec::new()
        };
        out.clear();
        self.ties
            .par_iter()
            .map(|&(t, b, offset)| {
                let [i, j, k] = model.triangles[t as usize];
                let p = vertices[i as usize].coords * b[0] as f64
                    + vertices[j as usize].coords * b[1] as f64
                    + vertices[k as usize].coords * b[2] as f64;
                let p = Point3::from(p);
                if offset != 0.0 {
                    p + normals[t as usize] * (offset as f64 * offset_scale)
                } else {
                    p
                }
            })
            .collect_into_vec(out);
    }
}

fn unit_normal(t: &[Point3<f64>; 3]) -> Vector3<f64> {
    (t[1] - t[0])
        .cross(&(t[2] - t[0]))
        .try_normalize(1e-300)
        .unwrap_or_else(Vector3::zeros)
}

/// Barycentric coordinates of `q` (a point of the triangle's plane).
fn barycentric(q: &Point3<f64>, t: &[Point3<f64>; 3]) -> [f64; 3] {
    let (v0, v1, v2) = (t[1] - t[0], t[2] - t[0], q - t[0]);
    let (d00, d01, d11) = (v0.dot(&v0), v0.dot(&v1), v1.dot(&v1));
    let (d20, d21) = (v2.dot(&v0), v2.dot(&v1));
    let denom = d00 * d11 - d01 * d01;
    if denom.abs() < 1e-300 {
        return [1.0, 0.0, 0.0];
    }
    let v = (d11 * d20 - d01 * d21) / denom;
    let w = (d00 * d21 - d01 * d20) / denom;
    [1.0 - v - w, v, w]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::border::Affine;
    use crate::subdivide::subdivide;

    #[test]
    fn a_subdivision_follows_exactly() {
        let mut coarse = crate::model::tests::grid(5, 4);
        for (i, p) in coarse.positions.iter_mut().enumerate() {
            p.z = (i % 3) as f64 * 0.3;
        }
        let dense = subdivide(&coarse, 3);
        let binding = Binding::new(&coarse, &dense.positions);
        // Any deformation of the coarse mesh: the bound dense mesh is the subdivision of it.
        let map = Affine {
            linear: crate::rigid::euler_rotation(0.2, 0.1, -0.3) * 1.2,
            offset: Vector3::new(1.0, 2.0, 3.0),
        };
        let mut moved = coarse.clone();
        for (i, p) in moved.positions.iter_mut().enumerate() {
            *p = map.apply(p) + Vector3::new(0.0, 0.0, (i % 2) as f64 * 0.1);
        }
        let expected = subdivide(&moved, 3);
        let mut out = Vec::new();
        binding.apply(&coarse, &moved.positions, 1.0, &mut out);
        assert_eq!(out.len(), dense.positions.len());
        let worst = out
            .iter()
            .zip(&expected.positions)
            .map(|(a, b)| (a - b).norm())
            .fold(0.0, f64::max);
        assert!(worst < 1e-5, "{worst}");
    }

    #[test]
    fn offsets_ride_on_the_normal() {
        let coarse = crate::model::tests::grid(3, 3);
        let above = [Point3::new(0.5, 0.5, 0.25)];
        let binding = Binding::new(&coarse, &above);
        let lifted: Vec<_> = coarse
            .positions
            .iter()
            .map(|p| p + Vector3::new(0.0, 0.0, 1.0))
            .collect();
        let mut out = Vec::new();
        binding.apply(&coarse, &lifted, 1.0, &mut out);
        assert!(
            (out[0] - Point3::new(0.5, 0.5, 1.25)).norm() < 1e-6,
            "{}",
            out[0]
        );
    }
}
