//! The texture against the truth: synthetic people (`../shared/data/ict-facekit`;
//! each test skips without it) wearing a known skin, photographed by two
//! phone cameras with their own exposure and white balance on a saturated
//! background, adapted from their marks, and textured from the photos.
// Test code: a failed unwrap is a failed test.
#![allow(clippy::unwrap_used, clippy::expect_used)]
use std::sync::OnceLock;

use face_core::adapt::{AdaptOptions, adapt_with};
use face_core::camera::ProfileSide;
use face_core::io::ict::{IctData, locate};
use face_core::model::Model;
use face_core::synthetic::photo::{Light, Skin, render_textured};
use face_core::synthetic::{
    DEFAULT_LAYOUT, PhoneParams, Rng, SHIPPED_MODES, ict_model_with_modes, phone_scene,
};
use face_core::texture::{
    Photo, Source, Texture, linear_of_srgb, mirror_plane, packed_uvs, srgb_of_linear, texture,
};
use image::{DynamicImage, Rgb, RgbImage};

struct Fixture {
    data: IctData,
    model: Model,
}

fn fixture() -> Option<&'static Fixture> {
    static FIXTURE: OnceLock<Option<Fixture>> = OnceLock::new();
    let f = FIXTURE.get_or_init(|| {
        let data = IctData::load(&locate()?).expect("the ICT data loads");
        let model = ict_model_with_modes(&data, DEFAULT_LAYOUT, SHIPPED_MODES).expect("model");
        Some(Fixture { data, model })
    });
    if f.is_none() {
        eprintln!("skipped: ../shared/data/ict-facekit not found (set FACEADAPT_ICT_DIR)");
    }
    f.as_ref()
}

const SIZE: u32 = 1024;
const BACKGROUND: [u8; 3] = [0, 255, 0];
/// The profile photo's exposure and white balance against the front's.
const PROFILE_GAIN: [f64; 3] = [1.35, 1.15, 0.85];

/// A skin tone with a pattern a misplaced texel shows: slow shading across
/// the layout and a fine check of about 20 texels.
fn true_skin(size: u32) -> RgbImage {
    RgbImage::from_fn(size, size, |x, y| {
        let (u, v) = (x as f64 / size as f64, y as f64 / size as f64);
        let slow = 1.0 + 0.12 * (6.0 * u).sin() * (5.0 * v).cos();
        let check = if ((x / 20) + (y / 20)) % 2 == 0 {
            1.0
        } else {
            -1.0
        };
        let base = [196.0, 146.0, 122.0];
        let amp = [22.0, 18.0, 14.0];
        Rgb(std::array::from_fn(|c| {
            (base[c] * slow + amp[c] * check).clamp(0.0, 255.0) as u8
        }))
    })
}

struct Case {
    texture: Texture,
    truth: RgbImage,
    ms: f64,
}

/// How the photos are taken.
#[derive(Clone, Copy)]
struct Shot {
    /// The light, from each camera's own side; `None`: unlit.
    light: Option<Light>,
    /// The profile's exposure and white balance against the front's.
    profile_gain: [f64; 3],
}

impl Default for Shot {
    fn default() -> Self {
        Shot {
            light: None,
            profile_gain: PROFILE_GAIN,
        }
    }
}

/// Person `seed`, photographed as `shot` says, adapted from noisy marks
/// with the true cameras, and textured on the adapted head, or on the true
/// one (where the photos agree to the pixel: what is left is the blend's
/// own error).
fn case(f: &Fixture, seed: u64, on_truth: bool, shot: Shot) -> Case {
    let mut rng = Rng::new(seed);
    let scene = phone_scene(
        &f.data,
        &mut rng,
        &PhoneParams::whole_head([1500, 2000], ProfileSide::Right),
    );
    let mesh = &f.model.mesh;
    let uvs = packed_uvs(mesh.uvs.as_ref().expect("the head has UVs"));
    let truth = true_skin(SIZE);
    let shoot = |camera, gain| {
        let skin = Skin {
            uvs: &uvs,
            texture: &truth,
            gain,
            background: BACKGROUND,
            light: shot.light,
        };
        DynamicImage::ImageRgb8(render_textured(
            camera,
            &scene.truth_in_rig,
            &mesh.triangles,
            &skin,
            scene.size_px,
        ))
        .to_rgba8()
    };
    let front = shoot(&scene.views.rig.front, [1.0; 3]);
    let profile = shoot(&scene.views.rig.profile, shot.profile_gain);
    let a = adapt_with(&f.model, &scene.views, &AdaptOptions::default()).unwrap();
    let photos = [
        Photo {
            camera: scene.views.rig.front,
            image: &front,
        },
        Photo {
            camera: scene.views.rig.profile,
            image: &profile,
        },
    ];
    let t0 = std::time::Instant::now();
    let texture = texture(
        &mesh.triangles,
        mesh.uvs.as_ref(),
        if on_truth {
            &scene.truth_in_rig
        } else {
            &a.vertices
        },
        mirror_plane(&f.model, &a).as_ref(),
        &photos,
        SIZE,
    )
    .unwrap();
    let ms = t0.elapsed().as_secs_f64() * 1e3;
    assert_eq!(texture.uvs, uvs);
    // FACEADAPT_TEXTURE_DUMP=dir keeps the photos and the texture to look at.
    if let Some(dir) = std::env::var_os("FACEADAPT_TEXTURE_DUMP") {
        let dir = std::path::Path::new(&dir);
        front.save(dir.join(format!("{seed}-front.png"))).unwrap();
        profile
            .save(dir.join(format!("{seed}-profile.png")))
            .unwrap();
        texture
            .image
            .save(dir.join(format!("{seed}-{on_truth}-texture.png")))
            .unwrap();
        texture
            .source_image()
            .save(dir.join(format!("{seed}-{on_truth}-source.png")))
            .unwrap();
    }
    Case { texture, truth, ms }
}

fn linear(s: u8) -> f64 {
    linear_of_srgb(s as f64 / 255.0)
}

fn srgb(l: f64) -> f64 {
    255.0 * srgb_of_linear(l.clamp(0.0, 1.0))
}

/// The texture's errors against the truth over the texels each photo gave,
/// after the one gain per channel that best matches the truth (a texture
/// can only be known up to the exposure): everywhere, on the band of
/// `band` texels along the seam between the photos, and away from it.
/// Each the mean absolute error per channel (sRGB, 0..255) and the mean
/// CIE delta E 2000.
fn errors(c: &Case, band: i64) -> [Error; 3] {
    let n = SIZE as i64;
    let direct = |k: i64| matches!(c.texture.source[k as usize], Source::Photo(_));
    let mut num = [0.0; 3];
    let mut den = [0.0; 3];
    for k in 0..n * n {
        if direct(k) {
            let r = c.texture.image.as_raw();
            let t = c.truth.as_raw();
            for ch in 0..3 {
                let (rv, tv) = (
                    linear(r[3 * k as usize + ch]),
                    linear(t[3 * k as usize + ch]),
                );
                num[ch] += rv * tv;
                den[ch] += tv * tv;
            }
        }
    }
    let gain: [f64; 3] = std::array::from_fn(|ch| num[ch] / den[ch]);
    let near_seam = |x: i64, y: i64| {
        let mut seen = [false; 2];
        for dy in -band..=band {
            for dx in -band..=band {
                let (xx, yy) = (x + dx, y + dy);
                if (0..n).contains(&xx)
                    && (0..n).contains(&yy)
                    && let Source::Photo(p) = c.texture.source[(yy * n + xx) as usize]
                {
                    seen[p as usize] = true;
                }
            }
        }
        seen[0] && seen[1]
    };
    let mut sums = [(0.0, 0.0, 0usize); 3];
    for y in 0..n {
        for x in 0..n {
            let k = y * n + x;
            if !direct(k) {
                continue;
            }
            let r = c.texture.image.get_pixel(x as u32, y as u32).0;
            let t = c.truth.get_pixel(x as u32, y as u32).0;
            let got = r.map(|v| v as f64);
            let want: [f64; 3] = std::array::from_fn(|ch| srgb(gain[ch] * linear(t[ch])));
            let e = (0..3).map(|ch| (got[ch] - want[ch]).abs()).sum::<f64>() / 3.0;
            let de = delta_e2000(lab(got), lab(want));
            let which = if near_seam(x, y) { 1 } else { 2 };
            for s in [0, which] {
                sums[s].0 += e;
                sums[s].1 += de;
                sums[s].2 += 1;
            }
        }
    }
    sums.map(|(e, de, k)| Error {
        mae: e / k.max(1) as f64,
        delta_e: de / k.max(1) as f64,
    })
}

/// Mean errors over a set of texels.
#[derive(Clone, Copy, Debug, Default)]
struct Error {
    /// Mean absolute error per channel, sRGB of 255.
    mae: f64,
    /// Mean CIE delta E 2000.
    delta_e: f64,
}

impl std::fmt::Display for Error {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:.1} / dE {:.2}", self.mae, self.delta_e)
    }
}

/// CIE L*a*b* (D65) of an sRGB colour of 0..255 per channel.
fn lab(rgb: [f64; 3]) -> [f64; 3] {
    let [r, g, b] = rgb.map(|v| linear_of_srgb((v / 255.0).clamp(0.0, 1.0)));
    let xyz = [
        (0.412_456_4 * r + 0.357_576_1 * g + 0.180_437_5 * b) / 0.950_47,
        0.212_672_9 * r + 0.715_152_2 * g + 0.072_175_0 * b,
        (0.019_333_9 * r + 0.119_192 * g + 0.950_304_1 * b) / 1.088_83,
    ];
    let f = |t: f64| {
        if t > (6.0f64 / 29.0).powi(3) {
            t.cbrt()
        } else {
            t / (3.0 * (6.0f64 / 29.0).powi(2)) + 4.0 / 29.0
        }
    };
    let [fx, fy, fz] = xyz.map(f);
    [116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)]
}

/// The CIEDE2000 colour difference of two L*a*b* colours (Sharma, Wu and
/// Dalal 2005, with kL = kC = kH = 1).
fn delta_e2000([l1, a1, b1]: [f64; 3], [l2, a2, b2]: [f64; 3]) -> f64 {
    use std::f64::consts::PI;
    let deg = |d: f64| d * PI / 180.0;
    let c_mean = (a1.hypot(b1) + a2.hypot(b2)) / 2.0;
    let g = 0.5 * (1.0 - (c_mean.powi(7) / (c_mean.powi(7) + 25f64.powi(7))).sqrt());
    let (a1, a2) = ((1.0 + g) * a1, (1.0 + g) * a2);
    let (c1, c2) = (a1.hypot(b1), a2.hypot(b2));
    let hue = |b: f64, a: f64| {
        if a == 0.0 && b == 0.0 {
            0.0
        } else {
            b.atan2(a).rem_euclid(2.0 * PI)
        }
    };
    let (h1, h2) = (hue(b1, a1), hue(b2, a2));
    let dl = l2 - l1;
    let dc = c2 - c1;
    let dh = if c1 * c2 == 0.0 {
        0.0
    } else if (h2 - h1).abs() <= PI {
        h2 - h1
    } else if h2 - h1 > PI {
        h2 - h1 - 2.0 * PI
    } else {
        h2 - h1 + 2.0 * PI
    };
    let dh_big = 2.0 * (c1 * c2).sqrt() * (dh / 2.0).sin();
    let l_mean = (l1 + l2) / 2.0;
    let c_mean = (c1 + c2) / 2.0;
    let h_mean = if c1 * c2 == 0.0 {
        h1 + h2
    } else if (h1 - h2).abs() <= PI {
        (h1 + h2) / 2.0
    } else if h1 + h2 < 2.0 * PI {
        (h1 + h2 + 2.0 * PI) / 2.0
    } else {
        (h1 + h2 - 2.0 * PI) / 2.0
    };
    let t = 1.0 - 0.17 * (h_mean - deg(30.0)).cos()
        + 0.24 * (2.0 * h_mean).cos()
        + 0.32 * (3.0 * h_mean + deg(6.0)).cos()
        - 0.20 * (4.0 * h_mean - deg(63.0)).cos();
    let d_theta = deg(30.0) * (-((h_mean - deg(275.0)) / deg(25.0)).powi(2)).exp();
    let rc = 2.0 * (c_mean.powi(7) / (c_mean.powi(7) + 25f64.powi(7))).sqrt();
    let sl = 1.0 + 0.015 * (l_mean - 50.0).powi(2) / (20.0 + (l_mean - 50.0).powi(2)).sqrt();
    let sc = 1.0 + 0.045 * c_mean;
    let sh = 1.0 + 0.015 * c_mean * t;
    let rt = -(2.0 * d_theta).sin() * rc;
    ((dl / sl).powi(2) + (dc / sc).powi(2) + (dh_big / sh).powi(2) + rt * (dc / sc) * (dh_big / sh))
        .sqrt()
}

#[test]
fn delta_e2000_matches_sharmas_published_pairs() {
    // Pairs 1, 7, 13, 17 and 25 of Sharma, Wu and Dalal's test data.
    let pairs = [
        ([50.0, 2.6772, -79.7751], [50.0, 0.0, -82.7485], 2.0425),
        ([50.0, 0.0, 0.0], [50.0, -1.0, 2.0], 2.3669),
        ([50.0, 2.49, -0.001], [50.0, -2.49, 0.0011], 7.2195),
        ([50.0, 2.5, 0.0], [73.0, 25.0, -18.0], 27.1492),
        (
            [60.2574, -34.0099, 36.2677],
            [60.4626, -34.1751, 39.4387],
            1.2644,
        ),
    ];
    for (a, b, want) in pairs {
        let got = delta_e2000(a, b);
        assert!(
            (got - want).abs() < 1e-4,
            "{a:?} {b:?}: {got} against {want}"
        );
    }
}

#[test]
fn the_texture_matches_the_true_skin_and_its_seam_does_not_show() {
    let Some(f) = fixture() else { return };
    let mut worst = [Error::default(); 3];
    for seed in [7101, 7102, 7103] {
        let c = case(f, seed, false, Shot::default());
        let [all, seam, away] = errors(&c, 6);
        let s = &c.texture.shares;
        eprintln!(
            "person {seed}: error {all} (seam {seam}, away {away}) of 255; front {:.0} %, profile {:.0} %, mirrored {:.0} %, filled {:.0} %; profile gain {:.2?}; {:.0} ms",
            100.0 * s.photos[0],
            100.0 * s.photos[1],
            100.0 * s.mirrored,
            100.0 * s.filled,
            c.texture.gains[1],
            c.ms
        );
        // The profile's exposure is undone: the gain found is the inverse
        // of the one it was shot with, within 5 %.
        for (ch, (found, shot)) in c.texture.gains[1].iter().zip(PROFILE_GAIN).enumerate() {
            let g = found * shot;
            assert!((g - 1.0).abs() < 0.05, "channel {ch}: {g}");
        }
        assert!(s.photos[0] + s.photos[1] > 0.4, "{s:?}");
        for (w, e) in worst.iter_mut().zip([all, seam, away]) {
            w.mae = w.mae.max(e.mae);
            w.delta_e = w.delta_e.max(e.delta_e);
        }
        // The seam lies where both photos see the skin at about 45 degrees,
        // where a millimetre of shape error moves a texel furthest in
        // either photo (on the true shape, below, the blend itself adds
        // nothing that shows).
        assert!(
            seam.mae <= away.mae * 1.25 && seam.delta_e <= away.delta_e * 1.25,
            "person {seed}: the seam's error {seam} against {away} away from it"
        );
    }
    // 9.8 to 13.2 of 255, delta E 3.4 to 4.5 measured (2026-12-21): the
    // shape's error of 1 to 2 mm moves the fine check by a few texels.
    assert!(worst[0].mae < 16.0 && worst[0].delta_e < 5.5, "{worst:?}");
}

#[test]
fn on_the_true_shape_the_seam_is_as_good_as_the_rest() {
    let Some(f) = fixture() else { return };
    for seed in [7101, 7102] {
        let c = case(f, seed, true, Shot::default());
        let [all, seam, away] = errors(&c, 6);
        eprintln!("person {seed} on the true head: error {all} (seam {seam}, away {away})");
        // Within a grey level (of 255) of the rest: the sampling of a
        // surface seen at 45 degrees, not the blend.
        assert!(
            seam.mae <= away.mae + 1.0,
            "person {seed}: seam {seam}, away {away}"
        );
        // Below 1, what an eye tells apart side by side (0.64 and 0.74
        // measured).
        assert!(all.mae < 4.0 && all.delta_e < 1.0, "person {seed}: {all}");
    }
}

#[test]
fn no_background_reaches_the_texture() {
    let Some(f) = fixture() else { return };
    let c = case(f, 7104, false, Shot::default());
    let mut green = 0;
    for (p, s) in c.texture.image.pixels().zip(&c.texture.source) {
        if *s == Source::Unused {
            continue;
        }
        let [r, g, b] = p.0.map(|v| v as i32);
        // The skin's green is below its red; the background's far above.
        if g - (r + b) / 2 > 60 {
            green += 1;
        }
    }
    assert_eq!(green, 0, "{green} texels took the background");
}

#[test]
fn light_from_each_camera_is_not_taken_for_exposure() {
    // Each photo lit from above and beside its own camera, as a flash or a
    // lamp beside it lights a face: the skin both photos see is lit in one
    // and turned from the light in the other.
    let Some(f) = fixture() else { return };
    let light = Light {
        towards: nalgebra::Vector3::new(-0.5, -0.4, -1.0),
        ambient: 0.35,
    };
    // The profile exposed a little darker, so that no photo is brighter
    // than the skin: what the texture clips, it clips itself.
    let shot = Shot {
        light: Some(light),
        profile_gain: [0.95, 0.9, 0.85],
    };
    let c = case(f, 7105, false, shot);
    let [all, seam, away] = errors(&c, 6);
    let covered = c.texture.source.iter().filter(|s| **s != Source::Unused);
    let clipped = c
        .texture
        .image
        .pixels()
        .zip(&c.texture.source)
        .filter(|(p, s)| **s != Source::Unused && p.0.contains(&255))
        .count() as f64
        / covered.count() as f64;
    eprintln!(
        "person 7105, lit: error {all} (seam {seam}, away {away}) against the unlit skin; profile gain {:.2?}; {:.3} % of texels clipped",
        c.texture.gains[1],
        100.0 * clipped
    );
    // The ratios vary with the light over the skin both see: no gain is
    // carried over the rest of the profile...
    assert_eq!(c.texture.gains[1], [1.0; 3]);
    // ...so none of it is washed out (every photo is darker than the skin).
    assert!(clipped < 1e-4, "{clipped}");
    // And the seam, where the two lights differ most, is matched.
    assert!(
        seam.mae <= away.mae * 1.25 && seam.delta_e <= away.delta_e * 1.25,
        "the seam's error {seam} against {away} away from it"
    );
}

#[test]
fn texels_two_triangles_share_take_the_one_the_photo_sees() {
    // Two squares laid on the same UV square, as a model that reuses one
    // patch of its texture for two parts of the head: one facing the
    // camera, one behind it, mirrored left to right, so that it would show
    // the photo's colours the wrong way round. Neither order of the two in
    // the mesh may let the hidden one through.
    use face_core::camera::Camera;
    use face_core::model::MeshUvs;
    use nalgebra::{Isometry3, Point3};
    let camera = Camera {
        fx: 200.0,
        fy: 200.0,
        cx: 100.0,
        cy: 100.0,
        camera_from_rig: Isometry3::identity(),
    };
    // Grey round the squares (pixels 60 to 140), red left of column 100,
    // blue right of it.
    let photo = image::RgbaImage::from_fn(200, 200, |x, y| {
        let inside = (55..145).contains(&x) && (55..145).contains(&y);
        image::Rgba(match (inside, x < 100) {
            (false, _) => [128, 128, 128, 255],
            (true, true) => [220, 30, 30, 255],
            (true, false) => [30, 30, 220, 255],
        })
    });
    // Seen: 0.4 wide at 1 m, u along +x. Hidden: 0.6 wide at 1.5 m (the
    // same pixels), u along -x.
    let seen = [
        [-0.2, -0.2, 1.0],
        [0.2, -0.2, 1.0],
        [0.2, 0.2, 1.0],
        [-0.2, 0.2, 1.0],
    ];
    let hidden = [
        [0.3, -0.3, 1.5],
        [-0.3, -0.3, 1.5],
        [-0.3, 0.3, 1.5],
        [0.3, 0.3, 1.5],
    ];
    let uvs = MeshUvs {
        texcoords: vec![[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]],
        triangles: vec![[0, 1, 2], [0, 2, 3], [0, 1, 2], [0, 2, 3]],
    };
    for hidden_first in [false, true] {
        // Both face the camera (the hidden one's corners run the other way
        // round): only their depth tells them apart.
        let (seen_t, hidden_t) = ([[0, 2, 1], [0, 3, 2]], [[4, 5, 6], [4, 6, 7]]);
        let (a, b) = if hidden_first {
            (hidden, seen)
        } else {
            (seen, hidden)
        };
        let vertices: Vec<Point3<f64>> = a
            .iter()
            .chain(&b)
            .map(|&[x, y, z]| Point3::new(x, y, z))
            .collect();
        let shift = |t: [[u32; 3]; 2], by: u32| t.map(|c| c.map(|i| (i + by) % 8));
        let triangles: Vec<[u32; 3]> = if hidden_first {
            [shift(hidden_t, 4), shift(seen_t, 4)].concat()
        } else {
            [seen_t, hidden_t].concat()
        };
        let photos = [Photo {
            camera,
            image: &photo,
        }];
        let t = texture(&triangles, Some(&uvs), &vertices, None, &photos, 64).unwrap();
        // The middle of the square's left and right halves (away from its
        // edges and from the colours' border): red, then blue.
        let [left, right] = [16u32, 48].map(|x| t.image.get_pixel(x, 32).0);
        assert!(
            left[0] > 150 && left[2] < 80,
            "hidden first {hidden_first}: left {left:?}"
        );
        assert!(
            right[2] > 150 && right[0] < 80,
            "hidden first {hidden_first}: right {right:?}"
        );
        assert_eq!(t.source[32 * 64 + 16], Source::Photo(0));
    }
}
