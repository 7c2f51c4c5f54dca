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
use face_core::synthetic::photo::{Skin, render_textured};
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

/// Person `seed`, photographed, adapted from noisy marks with the true
/// cameras, and textured on the adapted head, or on the true one (where
/// the photos agree to the pixel: what is left is the blend's own error).
fn case(f: &Fixture, seed: u64, on_truth: bool) -> Case {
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
    let profile = shoot(&scene.views.rig.profile, PROFILE_GAIN);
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

/// Mean absolute error per channel (sRGB, 0..255) of the texels each photo
/// gave, after the one gain per channel that best matches the truth (a
/// texture can only be known up to the exposure): everywhere, on the band
/// of `band` texels along the seam between the photos, and away from it.
fn errors(c: &Case, band: i64) -> [f64; 3] {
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
    let mut sums = [(0.0, 0usize); 3];
    for y in 0..n {
        for x in 0..n {
            let k = y * n + x;
            if !direct(k) {
                continue;
            }
            let r = c.texture.image.get_pixel(x as u32, y as u32).0;
            let t = c.truth.get_pixel(x as u32, y as u32).0;
            let e: f64 = (0..3)
                .map(|ch| (r[ch] as f64 - srgb(gain[ch] * linear(t[ch]))).abs())
                .sum::<f64>()
                / 3.0;
            let which = if near_seam(x, y) { 1 } else { 2 };
            for s in [0, which] {
                sums[s].0 += e;
                sums[s].1 += 1;
            }
        }
    }
    sums.map(|(e, k)| e / k.max(1) as f64)
}

#[test]
fn the_texture_matches_the_true_skin_and_its_seam_does_not_show() {
    let Some(f) = fixture() else { return };
    let mut worst = [0.0f64; 3];
    for seed in [7101, 7102, 7103] {
        let c = case(f, seed, false);
        let [all, seam, away] = errors(&c, 6);
        let s = &c.texture.shares;
        eprintln!(
            "person {seed}: error {all:.1} (seam {seam:.1}, away {away:.1}) of 255; front {:.0} %, profile {:.0} %, mirrored {:.0} %, filled {:.0} %; profile gain {:.2?}; {:.0} ms",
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
            *w = w.max(e);
        }
        // The seam lies where both photos see the skin at about 45 degrees,
        // where a millimetre of shape error moves a texel furthest in
        // either photo (on the true shape, below, the blend itself adds
        // nothing that shows).
        assert!(
            seam <= away * 1.25,
            "person {seed}: the seam's error {seam:.1} against {away:.1} away from it"
        );
    }
    // 9.8 to 13.2 measured (2026-12-21): the shape's error of 1 to 2 mm
    // moves the fine check by a few texels.
    assert!(worst[0] < 16.0, "{worst:?}");
}

#[test]
fn on_the_true_shape_the_seam_is_as_good_as_the_rest() {
    let Some(f) = fixture() else { return };
    for seed in [7101, 7102] {
        let c = case(f, seed, true);
        let [all, seam, away] = errors(&c, 6);
        eprintln!(
            "person {seed} on the true head: error {all:.1} (seam {seam:.1}, away {away:.1})"
        );
        // Within a grey level (of 255) of the rest: the sampling of a
        // surface seen at 45 degrees, not the blend.
        assert!(
            seam <= away + 1.0,
            "person {seed}: seam {seam:.1}, away {away:.1}"
        );
        assert!(all < 4.0, "person {seed}: {all:.1}");
    }
}

#[test]
fn no_background_reaches_the_texture() {
    let Some(f) = fixture() else { return };
    let c = case(f, 7104, false);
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
