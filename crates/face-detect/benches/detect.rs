//! Detection per photo (decoded already; the networks read once before):
//! `cargo bench -p face-detect`.
use criterion::{Criterion, criterion_group, criterion_main};
use face_core::io::output::shipped_head;

fn photo(name: &str) -> image::RgbImage {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../assets/examples/phone-1")
        .join(name);
    image::open(path).expect("example photo").to_rgb8()
}

fn bench(c: &mut Criterion) {
    let (front, profile) = (photo("front.jpg"), photo("profile.jpg"));
    let head = shipped_head().expect("shipped head");
    let m = &head.model;
    let _ = face_detect::front(front.clone());
    let mut g = c.benchmark_group("detect");
    g.sample_size(10);
    g.bench_function("front 3024x4032", |b| {
        b.iter(|| face_detect::front(front.clone()).expect("a face"))
    });
    let small = image::imageops::resize(&front, 756, 1008, image::imageops::FilterType::Triangle);
    g.bench_function("front 756x1008", |b| {
        b.iter(|| face_detect::front(small.clone()).expect("a face"))
    });
    g.bench_function("profile 3024x4032", |b| {
        b.iter(|| {
            face_detect::profile(profile.clone(), m, &m.mesh.positions, 3000.0, None)
                .expect("a head")
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
