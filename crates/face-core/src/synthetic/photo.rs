//! Photos of synthetic people: a z-buffered, smoothly shaded picture of a
//! true head through a camera, so that tests and examples have photos whose
//! feature points are known exactly.
use crate::camera::Camera;
use crate::io::export::vertex_normals;
use crate::io::ict::IctData;
use crate::model::MeshUvs;
use crate::texture::{linear_of_srgb, srgb_of_linear};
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
    size: [u32; 2],
    look: &Look,
) -> RgbImage {
    render_with_hair(camera, positions, triangles, size, look, None)
}

/// Hair over a head's scalp: a shell standing off the skin along its
/// normals, so that a photo's outline is the hair's, not the skull's.
#[derive(Clone, Debug, PartialEq)]
pub struct Hair {
    /// The hair's colour (sRGB, 0..255 per channel), fully lit.
    pub colour: [f64; 3],
    /// How far the hair stands off each vertex (the head's units); 0 where
    /// the skin is bare.
    pub thickness: Vec<f64>,
}

impl Hair {
    /// Hair of `thickness` (cm) on the scalp of an ICT-FaceKit person
    /// (`model`: their vertices in the model frame, cm: y up, z forward),
    /// fading to the skin over [`HAIRLINE_FADE`]: its hairline above the
    /// forehead halfway from the glabella to the top of the head, falling
    /// round the sides (above the ears) to the jaw's angle at the back.
    /// `None` where the features are not all there.
    pub fn on_scalp(
        data: &IctData,
        model: &[Point3<f64>],
        thickness: f64,
        colour: [f64; 3],
    ) -> Option<Hair> {
        let at = |name: &str| {
            data.features
                .iter()
                .find(|f| f.feature.name == name)
                .and_then(|f| model.get(f.feature.vertex as usize).copied())
        };
        let [glabella, top, back, nape] =
            ["glabella", "head_top", "head_back", "jaw_r_angle"].map(at);
        let (glabella, top, back, nape) = (glabella?, top?, back?, nape?);
        let front_y = glabella.y + 0.5 * (top.y - glabella.y);
        let thickness = model
            .iter()
            .map(|p| {
                let s = ((glabella.z - p.z) / (glabella.z - back.z)).clamp(0.0, 1.0);
                let hairline = front_y + (nape.y - front_y) * s * s;
                let t = ((p.y - hairline) / HAIRLINE_FADE).clamp(0.0, 1.0);
                thickness * t * t * (3.0 - 2.0 * t)
            })
            .collect();
        Some(Hair { colour, thickness })
    }
}

/// How far above its hairline hair reaches its full thickness, cm.
pub const HAIRLINE_FADE: f64 = 1.5;

/// The head `positions` (rig frame) with `triangles` and `hair` on them,
/// seen by `camera`.
pub fn render_with_hair(
    camera: &Camera,
    positions: &[Point3<f64>],
    triangles: &[[u32; 3]],
    size: [u32; 2],
    look: &Look,
    hair: Option<&Hair>,
) -> RgbImage {
    let mut normals = vertex_normals(positions, triangles);
    let (mut all, mut faces) = (positions.to_vec(), triangles.to_vec());
    if let Some(hair) = hair {
        let first = positions.len() as u32;
        let standing = |i: u32| hair.thickness.get(i as usize).is_some_and(|&t| t > 0.0);
        all.extend(
            positions
                .iter()
                .enumerate()
                .map(|(i, p)| p + normals[i] * hair.thickness.get(i).copied().unwrap_or(0.0)),
        );
        faces.extend(
            triangles
                .iter()
                .filter(|t| t.iter().all(|&i| standing(i)))
                .map(|t| t.map(|i| i + first)),
        );
        normals = vertex_normals(&all, &faces);
    }
    let rotation = camera.camera_from_rig.rotation;
    let light = look.light.normalize();
    let mut img = background(size, look.background);
    rasterise(camera, &all, &faces, &mut img, |k, screen, _, facing| {
        let on_hair = k >= triangles.len();
        if !facing && !on_hair {
            return INSIDE;
        }
        let [na, nb, nc] = faces[k].map(|i| rotation * normals[i as usize]);
        let n = (na * screen[0] + nb * screen[1] + nc * screen[2]).normalize();
        // Hair is seen from inside too, where its shell opens at the nape.
        let lit = |two_sided: bool| {
            let d = n.dot(&light);
            look.ambient + (1.0 - look.ambient) * if two_sided { d.abs() } else { d.max(0.0) }
        };
        match hair {
            // Strands: each triangle a little lighter or darker.
            Some(hair) if on_hair => {
                let strand =
                    0.8 + 0.4 * ((k as u64).wrapping_mul(2_654_435_761) % 1000) as f64 / 1000.0;
                hair.colour.map(|c| c * lit(true) * strand)
            }
            _ => look.skin.map(|s| s * lit(false)),
        }
    });
    img
}

/// A known skin for [`render_textured`].
#[derive(Clone, Copy, Debug)]
pub struct Skin<'a> {
    /// The UVs (OBJ convention, in `texture`'s unit square).
    pub uvs: &'a MeshUvs,
    /// The true texture.
    pub texture: &'a RgbImage,
    /// A gain per channel: this photo's own exposure and white balance.
    pub gain: [f64; 3],
    /// A flat background colour.
    pub background: [u8; 3],
    /// The light on the skin; `None`: unlit, the texture as it is.
    pub light: Option<Light>,
}

/// A light for [`render_textured`], acting on linear light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Light {
    /// The direction towards the light, in the camera's frame (x right,
    /// y down, z forward: a light behind the camera has a negative z).
    pub towards: Vector3<f64>,
    /// Light that reaches every surface, as a share of full light.
    pub ambient: f64,
}

/// The head `positions` (rig frame) with `triangles`, seen by `camera`,
/// each pixel the skin's texture there (nearest texel) times its gain and,
/// where it has one, its light.
pub fn render_textured(
    camera: &Camera,
    positions: &[Point3<f64>],
    triangles: &[[u32; 3]],
    skin: &Skin,
    size: [u32; 2],
) -> RgbImage {
    let Skin {
        uvs,
        texture,
        gain,
        background: background_colour,
        light,
    } = *skin;
    let normals = vertex_normals(positions, triangles);
    let rotation = camera.camera_from_rig.rotation;
    let mut img = background(size, Some(background_colour));
    let (tw, th) = (texture.width() as f64, texture.height() as f64);
    rasterise(camera, positions, triangles, &mut img, |k, _, l, facing| {
        if !facing {
            return INSIDE;
        }
        let [a, b, c] = uvs.triangles[k].map(|i| uvs.texcoords[i as usize]);
        let u = a[0] as f64 * l[0] + b[0] as f64 * l[1] + c[0] as f64 * l[2];
        let v = a[1] as f64 * l[0] + b[1] as f64 * l[1] + c[1] as f64 * l[2];
        let x = (u * tw).clamp(0.0, tw - 1.0) as u32;
        let y = ((1.0 - v) * th).clamp(0.0, th - 1.0) as u32;
        // The gain acts on light, not on the sRGB bytes.
        let t = texture.get_pixel(x, y).0;
        let lit = light.map_or(1.0, |light| {
            let [na, nb, nc] = triangles[k].map(|i| rotation * normals[i as usize]);
            let n = (na * l[0] + nb * l[1] + nc * l[2]).normalize();
            let diffuse = n.dot(&light.towards.normalize()).max(0.0);
            light.ambient + (1.0 - light.ambient) * diffuse
        });
        std::array::from_fn(|i| {
            let linear = linear_of_srgb(t[i] as f64 / 255.0) * gain[i] * lit;
            // Rounded: the rasteriser truncates.
            255.0 * srgb_of_linear(linear.min(1.0)) + 0.5
        })
    });
    img
}

fn background([w, h]: [u32; 2], colour: Option<[u8; 3]>) -> RgbImage {
    RgbImage::from_fn(w, h, |_, y| match colour {
        Some(c) => Rgb(c),
        None => {
            let t = y as f64 / h as f64;
            let g = (95.0 + 40.0 * t) as u8;
            Rgb([g, g, (g as f64 * 1.08).min(255.0) as u8])
        }
    })
}

/// Draws each triangle's nearest pixels into `img`, coloured by
/// `shade(triangle, screen weights, perspective-correct weights, facing)`.
fn rasterise(
    camera: &Camera,
    positions: &[Point3<f64>],
    triangles: &[[u32; 3]],
    img: &mut RgbImage,
    mut shade: impl FnMut(usize, [f64; 3], [f64; 3], bool) -> [f64; 3],
) {
    let (w, h) = img.dimensions();
    let cam: Vec<Point3<f64>> = positions
        .iter()
        .map(|p| camera.point_in_camera(p))
        .collect();
    let mut depth = vec![f64::INFINITY; (w * h) as usize];
    for (k, t) in triangles.iter().enumerate() {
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
                let inv = wa / a.z + wb / b.z + wc / c.z;
                let z = 1.0 / inv;
                let k_px = (y * w + x) as usize;
                if z >= depth[k_px] {
                    continue;
                }
                depth[k_px] = z;
                let l = [wa / a.z * z, wb / b.z * z, wc / c.z * z];
                let colour = shade(k, [wa, wb, wc], l, facing);
                img.put_pixel(x, y, Rgb(colour.map(|c| c.clamp(0.0, 255.0) as u8)));
            }
        }
    }
}
