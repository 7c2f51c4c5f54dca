//! Network inputs cut from a photo: a square of the photo, turned and
//! scaled, sampled bilinearly from a box-filtered pyramid so that a 12
//! megapixel photo shrunk to 128 pixels does not alias.
use image::RgbImage;
use nalgebra::{Point2, Vector2};

/// A photo and its halvings (each pixel the mean of four). The first
/// halving is made only where something samples it: the networks' crops
/// and the profile's outline take coarser ones, and the second is made
/// from the photo in one pass (as two halvings would round it), so a
/// 12-megapixel photo's first halving (9 MB) is neither written nor read.
pub struct Pyramid {
    photo: RgbImage,
    halved: std::sync::OnceLock<RgbImage>,
    /// The second halving and on.
    coarser: Vec<RgbImage>,
    /// Each level's width and height.
    sizes: Vec<(u32, u32)>,
}

impl Pyramid {
    /// Halves `photo` until its longer side is under 64 pixels.
    pub fn new(photo: RgbImage) -> Pyramid {
        let mut sizes = vec![photo.dimensions()];
        while let Some(&(w, h)) = sizes.last() {
            if w.max(h) < 64 || w < 2 || h < 2 {
                break;
            }
            sizes.push((w / 2, h / 2));
        }
        let mut coarser: Vec<RgbImage> = Vec::new();
        for _ in 2..sizes.len() {
            let next = match coarser.last() {
                Some(last) => halve(last),
                None => quarter(&photo),
            };
            coarser.push(next);
        }
        Pyramid {
            photo,
            halved: std::sync::OnceLock::new(),
            coarser,
            sizes,
        }
    }

    /// Level `k`: the photo, then its halvings.
    fn level(&self, k: usize) -> &RgbImage {
        match k {
            0 => &self.photo,
            1 => self.halved.get_or_init(|| halve(&self.photo)),
            _ => &self.coarser[k - 2],
        }
    }

    /// The photo's width and height in pixels.
    pub fn size(&self) -> [u32; 2] {
        let (w, h) = self.photo.dimensions();
        [w, h]
    }

    /// The smallest halving at least `rows` tall (the photo itself if it is
    /// shorter), and its scale against the photo (1, 1/2, 1/4, ...).
    pub fn at_least(&self, rows: u32) -> (&RgbImage, f64) {
        let k = self.sizes.iter().rposition(|s| s.1 >= rows).unwrap_or(0);
        (self.level(k), 0.5f64.powi(k as i32))
    }

    /// The full-size photo.
    pub fn photo(&self) -> &RgbImage {
        &self.photo
    }

    /// The level that a footprint of `footprint` photo pixels samples, and
    /// its scale against the photo.
    fn for_footprint(&self, footprint: f64) -> (&RgbImage, f64) {
        let level = (footprint.max(1.0).log2().floor() as usize).min(self.sizes.len() - 1);
        (self.level(level), 0.5f64.powi(level as i32))
    }
}

/// The colour of `img` at `(x, y)` (its pixels, the first spanning 0..1),
/// bilinear; black outside.
fn bilinear(img: &RgbImage, x: f64, y: f64) -> [f32; 3] {
    let (x, y) = (x - 0.5, y - 0.5);
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = ((x - x0) as f32, (y - y0) as f32);
    let (w, h) = (img.width() as i64, img.height() as i64);
    let raw = img.as_raw();
    let at = |ix: i64, iy: i64| -> [f32; 3] {
        if ix < 0 || iy < 0 || ix >= w || iy >= h {
            return [0.0; 3];
        }
        let i = 3 * (iy * w + ix) as usize;
        [raw[i], raw[i + 1], raw[i + 2]].map(f32::from)
    };
    let (ix, iy) = (x0 as i64, y0 as i64);
    let [a, b, c, d] = [
        at(ix, iy),
        at(ix + 1, iy),
        at(ix, iy + 1),
        at(ix + 1, iy + 1),
    ];
    std::array::from_fn(|k| {
        (a[k] * (1.0 - fx) + b[k] * fx) * (1.0 - fy) + (c[k] * (1.0 - fx) + d[k] * fx) * fy
    })
}

/// Each pixel of the result the mean of four of `img` (an odd last row or
/// column dropped).
fn halve(img: &RgbImage) -> RgbImage {
    let (w, h) = (img.width() / 2, img.height() / 2);
    let row = 3 * img.width() as usize;
    let mut out = vec![0u8; 3 * w as usize * h as usize];
    let mut sums = vec![0u16; row];
    let pairs = img.as_raw().chunks_exact(2 * row);
    for (pair, line) in pairs.zip(out.chunks_exact_mut(3 * w as usize)) {
        let (top, bottom) = pair.split_at(row);
        halve_rows(top, bottom, &mut sums, line);
    }
    // `out` holds exactly `w * h` pixels.
    RgbImage::from_raw(w, h, out).unwrap_or_else(|| RgbImage::new(w, h))
}

/// `halve(&halve(img))` in one pass, without the first halving's image
/// (each pair of its rows made, then halved).
fn quarter(img: &RgbImage) -> RgbImage {
    let (w, h) = (img.width() / 2 / 2, img.height() / 2 / 2);
    let row = 3 * img.width() as usize;
    let half_row = 3 * (img.width() / 2) as usize;
    let mut out = vec![0u8; 3 * w as usize * h as usize];
    let mut sums = vec![0u16; row];
    let mut halves = [vec![0u8; half_row], vec![0u8; half_row]];
    let quads = img.as_raw().chunks_exact(4 * row);
    for (quad, line) in quads.zip(out.chunks_exact_mut(3 * w as usize)) {
        for (pair, half) in quad.chunks_exact(2 * row).zip(&mut halves) {
            let (top, bottom) = pair.split_at(row);
            halve_rows(top, bottom, &mut sums, half);
        }
        let [top, bottom] = &halves;
        halve_rows(top, bottom, &mut sums[..half_row], line);
    }
    RgbImage::from_raw(w, h, out).unwrap_or_else(|| RgbImage::new(w, h))
}

/// One row of a halving into `out`: each pixel the mean of four of the RGB
/// rows `top` and `bottom` (`sums`: room for a row). Row slices summed,
/// then neighbouring pixels: loops the compiler turns into vector code
/// (the first halving of a 12-megapixel photo is a good part of a
/// detection's time).
fn halve_rows(top: &[u8], bottom: &[u8], sums: &mut [u16], out: &mut [u8]) {
    for ((s, t), b) in sums.iter_mut().zip(top).zip(bottom) {
        *s = u16::from(*t) + u16::from(*b);
    }
    for (o, p) in out.chunks_exact_mut(3).zip(sums.chunks_exact(6)) {
        for c in 0..3 {
            o[c] = ((p[c] + p[c + 3] + 2) / 4) as u8;
        }
    }
}

/// A square of the photo: centre, side (photo pixels) and the direction of
/// its x axis (a unit vector; its y axis is that turned a quarter clockwise
/// on the screen).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Square {
    /// Centre, photo pixels.
    pub centre: Point2<f64>,
    /// Side, photo pixels.
    pub side: f64,
    /// The square's x axis in the photo (unit).
    pub x_axis: Vector2<f64>,
}

impl Square {
    /// The photo point of `(u, v)` in a crop of `n x n` pixels of this square.
    pub fn to_photo(&self, u: f64, v: f64, n: f64) -> Point2<f64> {
        let y_axis = Vector2::new(-self.x_axis.y, self.x_axis.x);
        self.centre
            + self.x_axis * ((u / n - 0.5) * self.side)
            + y_axis * ((v / n - 0.5) * self.side)
    }

    /// The crop coordinates `(u, v)` of a photo point, in a crop of `n x n`.
    pub fn from_photo(&self, p: Point2<f64>, n: f64) -> Point2<f64> {
        let y_axis = Vector2::new(-self.x_axis.y, self.x_axis.x);
        let d = p - self.centre;
        Point2::new(
            (d.dot(&self.x_axis) / self.side + 0.5) * n,
            (d.dot(&y_axis) / self.side + 0.5) * n,
        )
    }

    /// The whole photo, letterboxed into a square (upright).
    pub fn letterbox(size: [u32; 2]) -> Square {
        let [w, h] = size.map(f64::from);
        Square {
            centre: Point2::new(w / 2.0, h / 2.0),
            side: w.max(h),
            x_axis: Vector2::x(),
        }
    }
}

/// The `n x n` RGB crop of `square`, each channel `c` mapped to
/// `c * scale + offset` (rows of pixels, RGB interleaved).
pub fn crop(pyramid: &Pyramid, square: &Square, n: usize, scale: f32, offset: f32) -> Vec<f32> {
    let (img, to_level) = pyramid.for_footprint(square.side / n as f64);
    let mut out = Vec::with_capacity(n * n * 3);
    for v in 0..n {
        for u in 0..n {
            let p = square.to_photo(u as f64 + 0.5, v as f64 + 0.5, n as f64) * to_level;
            out.extend(bilinear(img, p.x, p.y).map(|c| c * scale + offset));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_halving_is_the_mean_of_four_with_odd_edges_dropped() {
        let img = RgbImage::from_fn(7, 5, |x, y| {
            image::Rgb([x * 30, y * 50, (x * y) * 7].map(|v| v as u8))
        });
        let half = halve(&img);
        assert_eq!(half.dimensions(), (3, 2));
        for (x, y, p) in half.enumerate_pixels() {
            for c in 0..3 {
                let sum: u32 = [(0, 0), (1, 0), (0, 1), (1, 1)]
                    .iter()
                    .map(|(dx, dy)| u32::from(img.get_pixel(2 * x + dx, 2 * y + dy)[c]))
                    .sum();
                assert_eq!(
                    u32::from(p[c]),
                    (sum + 2) / 4,
                    "pixel {x}, {y}, channel {c}"
                );
            }
        }
    }

    #[test]
    fn a_quarter_is_two_halvings_and_a_pyramid_has_them_all() {
        let img = RgbImage::from_fn(203, 141, |x, y| {
            image::Rgb([x * 31 + y, y * 53 + x * x, (x * y) * 7].map(|v| (v % 256) as u8))
        });
        assert_eq!(quarter(&img), halve(&halve(&img)));
        let pyramid = Pyramid::new(img.clone());
        let mut level = img;
        for k in 0..pyramid.sizes.len() {
            assert_eq!(pyramid.level(k), &level, "level {k}");
            level = halve(&level);
        }
        let last = pyramid.sizes[pyramid.sizes.len() - 1];
        assert_eq!(last, (50, 35), "halved until under 64 pixels");
    }

    #[test]
    fn a_square_maps_there_and_back() {
        let s = Square {
            centre: Point2::new(300.0, 200.0),
            side: 150.0,
            x_axis: Vector2::new(0.6, 0.8),
        };
        let p = s.to_photo(10.0, 170.0, 192.0);
        let q = s.from_photo(p, 192.0);
        assert!((q - Point2::new(10.0, 170.0)).norm() < 1e-9);
        // The crop's centre is the square's.
        assert!((s.to_photo(96.0, 96.0, 192.0) - s.centre).norm() < 1e-9);
    }

    #[test]
    fn a_crop_keeps_the_mean_colour_of_a_shrunk_checkerboard() {
        let photo = RgbImage::from_fn(1024, 1024, |x, y| {
            let on = (x + y) % 2 == 0;
            image::Rgb(if on { [255; 3] } else { [0; 3] })
        });
        let pyramid = Pyramid::new(photo);
        let input = crop(&pyramid, &Square::letterbox([1024, 1024]), 128, 1.0, 0.0);
        let spread = input
            .iter()
            .fold((f32::MAX, f32::MIN), |(a, b), &c| (a.min(c), b.max(c)));
        assert!(spread.0 > 120.0 && spread.1 < 135.0, "{spread:?}");
    }
}
