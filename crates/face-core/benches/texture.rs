//! The texture of the shipped-size head from two 12-megapixel phone photos
//! (needs `../shared/data`; prints a note and measures nothing without it).
//!
//! `cargo bench -p face-core --bench texture`
use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use face_core::adapt::{AdaptOptions, adapt_with};
use face_core::camera::ProfileSide;
use face_core::io::ict::{IctData, locate};
use face_core::synthetic::photo::{Skin, render_textured};
use face_core::synthetic::{
    DEFAULT_LAYOUT, PhoneParams, Rng, SHIPPED_MODES, ict_model_with_modes, phone_scene,
};
use face_core::texture::{ImageFormat, Photo, encode, mirror_plane, packed_uvs, texture};
use image::{DynamicImage, Rgb, RgbImage};

fn bench(c: &mut Criterion) {
    let Some(dir) = locate() else {
        eprintln!("skipped: ../shared/data/ict-facekit not found");
        return;
    };
    let data = IctData::load(&dir).expect("ICT data");
    let model = ict_model_with_modes(&data, DEFAULT_LAYOUT, SHIPPED_MODES).expect("model");
    let scene = phone_scene(
        &data,
        &mut Rng::new(5),
        &PhoneParams::whole_head([3024, 4032], ProfileSide::Right),
    );
    let mesh = &model.mesh;
    let uvs = packed_uvs(mesh.uvs.as_ref().expect("UVs"));
    let skin = RgbImage::from_fn(2048, 2048, |x, y| {
        let check = ((x / 24 + y / 24) % 2) as u8 * 30;
        Rgb([190 + check / 2, 140 + check / 3, 120])
    });
    let shoot = |camera| {
        let look = Skin {
            uvs: &uvs,
            texture: &skin,
            gain: [1.0; 3],
            background: [40, 90, 160],
            light: None,
        };
        let img = render_textured(
            camera,
            &scene.truth_in_rig,
            &mesh.triangles,
            &look,
            scene.size_px,
        );
        DynamicImage::ImageRgb8(img).to_rgba8()
    };
    let front = shoot(&scene.views.rig.front);
    let profile = shoot(&scene.views.rig.profile);
    let a = adapt_with(&model, &scene.views, &AdaptOptions::default()).expect("adapts");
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
    let plane = mirror_plane(&model, &a);
    let make = |size| {
        texture(
            &mesh.triangles,
            mesh.uvs.as_ref(),
            &a.vertices,
            plane.as_ref(),
            &photos,
            size,
        )
        .expect("a texture")
    };
    let mut group = c.benchmark_group("texture");
    group.sample_size(10);
    for size in [1024, 2048] {
        group.bench_function(
            format!("texture {size} x {size} from two 3024 x 4032 photos"),
            |b| b.iter(|| black_box(make(size))),
        );
    }
    let made = make(2048);
    for format in [ImageFormat::Png, ImageFormat::Jpeg] {
        group.bench_function(format!("encode 2048 x 2048 as {format:?}"), |b| {
            b.iter(|| black_box(encode(&made.image, format)))
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
