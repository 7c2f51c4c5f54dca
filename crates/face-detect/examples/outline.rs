//! `cargo run -p face-detect --example outline -- PHOTO OUT.png`: the
//! profile photo's silhouette (white) and front edges, for looking at.
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let img = image::open(&args[1]).expect("photo").to_rgb8();
    let pyramid = face_detect::sampling::Pyramid::new(img);
    let (work, scale) = pyramid.at_least(800);
    let shape = face_detect::silhouette::Silhouette::of(work);
    eprintln!(
        "scale {scale}, area {} of {}, top {:?}",
        shape.area(),
        shape.width * shape.height,
        shape.top()
    );
    let out = image::GrayImage::from_fn(shape.width as u32, shape.height as u32, |x, y| {
        image::Luma([if shape.inside[y as usize * shape.width + x as usize] {
            255
        } else {
            0
        }])
    });
    out.save(&args[2]).expect("write");
}
