//! Detection per photo (decoded already, its copy for the call not timed;
//! the networks read once before):
//! `cargo bench -p face-detect`.
use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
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
        b.iter_batched(
            || front.clone(),
            |p| face_detect::front(p).expect("a face"),
            BatchSize::LargeInput,
        )
    });
    let small = image::imageops::resize(&front, 756, 1008, image::imageops::FilterType::Triangle);
    g.bench_function("front 756x1008", |b| {
        b.iter_batched(
            || small.clone(),
            |p| face_detect::front(p).expect("a face"),
            BatchSize::LargeInput,
        )
    });
    g.bench_function("profile 3024x4032", |b| {
        b.iter_batched(
            || profile.clone(),
            |p| face_detect::profile(p, m, &m.mesh.positions, 3000.0, None, true).expect("a head"),
            BatchSize::LargeInput,
        )
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
