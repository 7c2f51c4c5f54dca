//! The mesh drawn over a photo as a wireframe (the paper's Figure 4): the
//! edges of the triangles that face the camera, projected by the view's
//! camera, as one egui mesh of thin quads.
use std::collections::HashMap;

use egui::{Color32, Pos2, epaint::Mesh as EguiMesh};
use face_core::camera::Camera;
use nalgebra::Point3;

/// The unique edges of a triangle mesh and the (one or two) triangles of each.
pub struct Edges {
    ends: Vec<[u32; 2]>,
    faces: Vec<[u32; 2]>,
}

const NONE: u32 = u32::MAX;

impl Edges {
    /// The edges of `triangles`.
    pub fn new(triangles: &[[u32; 3]]) -> Edges {
        let mut index: HashMap<[u32; 2], usize> = HashMap::new();
        let (mut ends, mut faces) = (Vec::new(), Vec::new());
        for (t, tri) in triangles.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                let key = [a.min(b), a.max(b)];
                let e = *index.entry(key).or_insert_with(|| {
                    ends.push(key);
                    faces.push([NONE, NONE]);
                    ends.len() - 1
                });
                let slot = usize::from(faces[e][0] != NONE);
                faces[e][slot.min(1)] = t as u32;
            }
        }
        Edges { ends, faces }
    }

    /// Number of edges.
    pub fn len(&self) -> usize {
        self.ends.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.ends.is_empty()
    }
}

/// The wireframe of `vertices` (rig frame) seen by `camera`, mapped from
/// image pixels to the screen by `to_screen`.
pub fn wireframe(
    camera: &Camera,
    vertices: &[Point3<f64>],
    triangles: &[[u32; 3]],
    edges: &Edges,
    to_screen: impl Fn(f64, f64) -> Pos2,
    colour: Color32,
    width: f32,
) -> EguiMesh {
    let projected: Vec<Option<Pos2>> = vertices
        .iter()
        .map(|v| camera.project(v).map(|p| to_screen(p.x, p.y)))
        .collect();
    // A triangle faces the camera when its screen winding is clockwise
    // (the mesh winds counter-clockwise seen from outside; the screen's y
    // points down).
    let facing: Vec<bool> = triangles
        .iter()
        .map(|t| match t.map(|i| projected[i as usize]) {
            [Some(a), Some(b), Some(c)] => (b - a).x * (c - a).y - (b - a).y * (c - a).x < 0.0,
            _ => false,
        })
        .collect();
    let mut mesh = EguiMesh::default();
    for (ends, faces) in edges.ends.iter().zip(&edges.faces) {
        let seen = faces.iter().any(|&f| f != NONE && facing[f as usize]);
        if !seen {
            continue;
        }
        let (Some(a), Some(b)) = (projected[ends[0] as usize], projected[ends[1] as usize]) else {
            continue;
        };
        let d = b - a;
        let len = d.length();
        if len < 0.25 {
            continue;
        }
        let n = egui::vec2(-d.y, d.x) * (0.5 * width / len);
        let i = mesh.vertices.len() as u32;
        for p in [a - n, a + n, b + n, b - n] {
            mesh.colored_vertex(p, colour);
        }
        mesh.add_triangle(i, i + 1, i + 2);
        mesh.add_triangle(i, i + 2, i + 3);
    }
    mesh
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_quad_has_five_edges_and_shows_only_when_facing() {
        let triangles = [[0, 1, 2], [0, 2, 3]];
        let edges = Edges::new(&triangles);
        assert_eq!(edges.len(), 5);
        // A unit square in front of a camera looking along +z.
        let camera = Camera {
            fx: 100.0,
            fy: 100.0,
            cx: 0.0,
            cy: 0.0,
            camera_from_rig: nalgebra::Isometry3::identity(),
        };
        let square = |z: f64, flip: f64| {
            vec![
                Point3::new(0.0, 0.0, z),
                Point3::new(flip, 0.0, z),
                Point3::new(flip, -1.0, z),
                Point3::new(0.0, -1.0, z),
            ]
        };
        let screen = |x: f64, y: f64| Pos2::new(x as f32, y as f32);
        let front = wireframe(
            &camera,
            &square(5.0, 1.0),
            &triangles,
            &edges,
            screen,
            Color32::WHITE,
            1.0,
        );
        assert_eq!(front.vertices.len(), 5 * 4);
        let back = wireframe(
            &camera,
            &square(5.0, -1.0),
            &triangles,
            &edges,
            screen,
            Color32::WHITE,
            1.0,
        );
        assert!(back.vertices.is_empty());
        let behind = wireframe(
            &camera,
            &square(-5.0, 1.0),
            &triangles,
            &edges,
            screen,
            Color32::WHITE,
            1.0,
        );
        assert!(behind.vertices.is_empty());
    }
}
