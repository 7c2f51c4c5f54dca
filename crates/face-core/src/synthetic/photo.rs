//! Photos of synthetic people: a z-buffered, smoothly shaded picture of a
//! true head through a camera, so that tests and examples have photos whose
//! feature points are known exactly.
use crate::camera::Camera;
use crate::io::export::vertex_normals;
use image::{Rgb, RgbImage};
use nalgebra::{Point3, Vector3};

/// How a photo looks: skin colour, where the light comes from, and the
/// background.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Look {
    /// Skin colour (sRGB, 0..255 per channel), fully lit.
    pub skin: [f64; 3],
    /// The direction towards the light, in the camera's frame (x right,
    /// y down, z forward: a light behind the camera has a negative z).
    pub light: Vector3<f64>,
    /// Light that reaches every surface, as a share of full light.
    pub ambient: f64,
    /// A flat background colour; `None`: a grey top-to-bottom gradient.
    pub background: Option<[u8; 3]>,
}

impl Default for Look {
    fn default() -> Self {
        Look {
            skin: SKIN,
            light: Vector3::new(-0.3, -0.5, -1.0),
            ambient: 0.3,
            background: None,
        }
    }
}

const SKIN: [f64; 3] = [222.0, 180.0, 155.0];
const INSIDE: [f64; 3] = [60.0, 35.0, 35.0];

/// The head `positions` (rig frame) with `triangles`, seen by `camera`, in
/// the default [`Look`].
pub fn render(
    camera: &Camera,
    positions: &[Point3<f64>],
    triangles: &[[u32; 3]],
    size: [u32; 2],
) -> RgbImage {
    render_with(camera, positions, triangles, size, &Look::default())
}

/// The head `positions` (rig frame) with `triangles`, seen by `camera`.
pub fn render_with(
    camera: &Camera,
    positions: &[Point3<f64>],
    triangles: &[[u32; 3]],
    [w, h]: [u32; 2],
    look: &Look,
) -> RgbImage {
    let mut img = RgbImage::from_fn(w, h, |_, y| match look.background {
        Some(c) => Rgb(c),
        None => {
            let t = y as f64 / h as f64;
            let g = (95.0 + 40.0 * t) as u8;
            Rgb([g, g, (g as f64 * 1.08).min(255.0) as u8])
        }
    });
    let normals = vertex_normals(positions, triangles);
    let rotation = camera.camera_from_rig.rotation;
    let cam: Vec<Point3<f64>> = positions
        .iter()
        .map(|p| camera.point_in_camera(p))
        .collect();
    let light = look.light.normalize();
    let mut depth = vec![f64::INFINITY; (w * h) as usize];
    for t in triangles {
        let [a, b, c] = t.map(|i| cam[i as usize]);
        if a.z <= 0.0 || b.z <= 0.0 || c.z <= 0.0 {
            continue;
        }
        let px = |p: Point3<f64>| {
            [
                camera.fx * p.x / p.z + camera.cx,
                camera.fy * p.y / p.z + camera.cy,
            ]
        };
        let [pa, pb, pc] = [px(a), px(b), px(c)];
        let area = (pb[0] - pa[0]) * (pc[1] - pa[1]) - (pb[1] - pa[1]) * (pc[0] - pa[0]);
        if area.abs() < 1e-12 {
            continue;
        }
        let facing = (b - a).cross(&(c - a)).dot(&a.coords) < 0.0;
        let [na, nb, nc] = t.map(|i| rotation * normals[i as usize]);
        let x0 = pa[0].min(pb[0]).min(pc[0]).floor().max(0.0) as u32;
        let x1 = pa[0].max(pb[0]).max(pc[0]).ceil().min(w as f64 - 1.0) as u32;
        let y0 = pa[1].min(pb[1]).min(pc[1]).floor().max(0.0) as u32;
        let y1 = pa[1].max(pb[1]).max(pc[1]).ceil().min(h as f64 - 1.0) as u32;
        for y in y0..=y1 {
            for x in x0..=x1 {
                let (sx, sy) = (x as f64 + 0.5, y as f64 + 0.5);
                let wa = ((pb[0] - sx) * (pc[1] - sy) - (pb[1] - sy) * (pc[0] - sx)) / area;
                let wb = ((pc[0] - sx) * (pa[1] - sy) - (pc[1] - sy) * (pa[0] - sx)) / area;
                let wc = 1.0 - wa - wb;
                if wa < 0.0 || wb < 0.0 || wc < 0.0 {
                    continue;
                }
                let z = 1.0 / (wa / a.z + wb / b.z + wc / c.z);
                let k = (y * w + x) as usize;
                if z >= depth[k] {
                    continue;
                }
                depth[k] = z;
                let n = (na * wa + nb * wb + nc * wc).normalize();
                let colour = if facing {
                    let diffuse = n.dot(&light).max(0.0);
                    look.skin
                        .map(|s| s * (look.ambient + (1.0 - look.ambient) * diffuse))
                } else {
                    INSIDE
                };
                img.put_pixel(x, y, Rgb(colour.map(|c| c.clamp(0.0, 255.0) as u8)));
            }
        }
    }
    img
}
