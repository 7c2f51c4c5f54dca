//! `cargo run --release -p face-detect --example find -- PHOTO [OUT.png]`:
//! the face and its points in a photo, drawn (landmarks grey, features red).
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let Some(path) = args.get(1) else {
        eprintln!("usage: find PHOTO [OUT.png]");
        std::process::exit(2);
    };
    let photo = face_detect::photo::read_photo(std::path::Path::new(path)).unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(2)
    });
    let mut img = image::DynamicImage::from(photo).to_rgb8();
    // The first call reads and optimises the networks; the second is timed.
    let _ = face_detect::front(img.clone());
    let t = std::time::Instant::now();
    let found = match face_detect::front(img.clone()) {
        Ok(f) => f,
        Err(e) => {
            eprintln!("{path}: {e}");
            std::process::exit(1)
        }
    };
    eprintln!(
        "{:.1} ms: score {:.2}, presence {:.2}, eye span {:.0} px, {} points; {:?}",
        t.elapsed().as_secs_f64() * 1e3,
        found.face.score,
        found.face.presence,
        found.face.eye_span(),
        found.points.len(),
        found.warnings
    );
    let r = (img.width().max(img.height()) / 400).max(1) as i64;
    let mut dot = |x: f64, y: f64, c: [u8; 3], r: i64| {
        for dy in -r..=r {
            for dx in -r..=r {
                let (px, py) = (x as i64 + dx, y as i64 + dy);
                if px >= 0 && py >= 0 && (px as u32) < img.width() && (py as u32) < img.height() {
                    img.put_pixel(px as u32, py as u32, image::Rgb(c));
                }
            }
        }
    };
    for p in &found.face.landmarks {
        dot(p.x, p.y, [200, 200, 200], r / 2);
    }
    for (name, p) in &found.points {
        println!(
            "{name} {:.1} {:.1} conf {:.2}",
            p.at.x, p.at.y, p.confidence
        );
        dot(p.at.x, p.at.y, [255, 0, 0], r);
    }
    if let Some(out) = args.get(2) {
        img.save(out).expect("write");
    }
}
