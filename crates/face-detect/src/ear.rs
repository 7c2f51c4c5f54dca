//! The ear in a profile photo: the one part of the head's side whose folds
//! shade it in many small steps, where the cheek, temple and skull around
//! it are smooth. It lies well off the face's midline, so where it is
//! tells how far round the side the photo was taken, which the midline's
//! bumps and hollows cannot.
use image::RgbImage;
use nalgebra::Point2;

use crate::mean_colour::MeanColour;
use crate::silhouette::Silhouette;

/// The ear's box, head depths (the nose tip to the back of the head): its
/// width and height.
const EAR_SIZE: [f64; 2] = [0.14, 0.28];

/// Where the ear's centre is searched, head depths from the nose tip: how
/// far behind it, and how far each way of that (the photos of a phone
/// user's side view, 70 to 110 degrees from the front, move it by about
/// 0.2); how far above it, and each way of that.
const BEHIND: (f64, f64) = (0.62, 0.25);
const ABOVE: (f64, f64) = (0.07, 0.15);

/// Pixels this close to the person's outline (head depths) are left out:
/// the outline's own step against the background is not a fold.
const RIM: f64 = 0.04;

/// Where the skin's colour is sampled, head depths from the nose tip: the
/// cheek behind and below it, a square of this side.
const CHEEK: [f64; 3] = [0.3, 0.08, 0.1];

/// A pixel whose colour (the log ratios of red and blue to green, which
/// shading leaves as they are, of the mean colour about it) lies farther
/// than this from the cheek's is not skin: hair, whose strands shade it in
/// steps as an ear's folds do. Measured on rendered skin and hair, whose
/// shading scales the colour alone; a real ear may be redder than the
/// cheek, and a real shadow bluer.
const MAX_SKIN_CHROMA: f64 = 0.08;

/// An ear found: its centre (pixels of the image searched) and how much
/// more it is shaded in steps than the head's side around it (its box's
/// mean gradient over the search window's median box).
#[derive(Clone, Copy, Debug)]
pub struct Ear {
    pub at: Point2<f64>,
    pub contrast: f64,
}

/// The ear of the head in `img` (`shape` its silhouette) whose nose tip is
/// at `nose`, facing `+x` (`forward` 1) or `-x` (-1), `depth` pixels from
/// nose tip to the back of the head. None where the window falls outside
/// the photo.
pub fn find_ear(
    img: &RgbImage,
    shape: &Silhouette,
    nose: Point2<f64>,
    forward: f64,
    depth: f64,
) -> Option<Ear> {
    let (w, h) = (shape.width, shape.height);
    let px = |k: f64| (k * depth).round().max(1.0) as usize;
    let [bw, bh] = EAR_SIZE.map(px);
    let rim = px(RIM);
    // The window of box centres.
    let cx = nose.x - forward * BEHIND.0 * depth;
    let cy = nose.y - ABOVE.0 * depth;
    let (rx, ry) = (BEHIND.1 * depth, ABOVE.1 * depth);
    let x0 = (cx - rx - bw as f64 / 2.0).max(0.0) as usize;
    let y0 = (cy - ry - bh as f64 / 2.0).max(0.0) as usize;
    let x1 = ((cx + rx + bw as f64 / 2.0) as usize).min(w.saturating_sub(1));
    let y1 = ((cy + ry + bh as f64 / 2.0) as usize).min(h.saturating_sub(1));
    if x1 <= x0 + bw + 2 || y1 <= y0 + bh + 2 {
        return None;
    }
    // Skin: the person, in a colour near the cheek's, each pixel judged by
    // the mean colour about it (a photo's grain moves one dark pixel's
    // ratios far).
    let skin = cheek_chroma(img, shape, nose, forward, depth);
    let (ex0, ey0) = (x0.saturating_sub(rim), y0.saturating_sub(rim));
    let (ex1, ey1) = ((x1 + rim).min(w - 1), (y1 + rim).min(h - 1));
    let mean = MeanColour::new(img, [ex0, ey0], [ex1, ey1], (rim / 2).max(1));
    let ew = ex1 - ex0 + 1;
    let mask: Vec<bool> = (ey0..=ey1)
        .flat_map(|b| (ex0..=ex1).map(move |a| (a, b)))
        .map(|(a, b)| {
            shape.inside[b * w + a]
                && skin.is_none_or(|c| {
                    let d = chroma(mean.at(a, b));
                    (d[0] - c[0]).hypot(d[1] - c[1]) <= MAX_SKIN_CHROMA
                })
        })
        .collect();
    let skin_like = |a: usize, b: usize| mask[(b - ey0) * ew + (a - ex0)];
    let inside = |x: usize, y: usize| {
        x >= rim
            && y >= rim
            && x + rim < w
            && y + rim < h
            && [
                (x, y),
                (x - rim, y),
                (x + rim, y),
                (x, y - rim),
                (x, y + rim),
            ]
            .iter()
            .all(|&(a, b)| skin_like(a, b))
    };
    let luma = |x: usize, y: usize| {
        let p = img.get_pixel(x as u32, y as u32).0;
        0.299 * f64::from(p[0]) + 0.587 * f64::from(p[1]) + 0.114 * f64::from(p[2])
    };
    // The gradient's size on each pixel of the window (inside the person,
    // off the rim), summed into an integral image.
    let (ww, wh) = (x1 - x0 + 1, y1 - y0 + 1);
    let mut sum = vec![0f64; (ww + 1) * (wh + 1)];
    let mut grad = vec![0f64; ww * wh];
    for y in 0..wh {
        for x in 0..ww {
            let (a, b) = (x0 + x, y0 + y);
            if a > 0 && b > 0 && a + 1 < w && b + 1 < h && inside(a, b) {
                grad[y * ww + x] =
                    (luma(a + 1, b) - luma(a - 1, b)).hypot(luma(a, b + 1) - luma(a, b - 1));
            }
        }
    }
    for y in 0..wh {
        let mut row = 0.0;
        for x in 0..ww {
            row += grad[y * ww + x];
            sum[(y + 1) * (ww + 1) + x + 1] = sum[y * (ww + 1) + x + 1] + row;
        }
    }
    let boxed = |x: usize, y: usize| {
        // The box with top left (x, y), window pixels.
        let at = |a: usize, b: usize| sum[b * (ww + 1) + a];
        at(x + bw, y + bh) - at(x, y + bh) - at(x + bw, y) + at(x, y)
    };
    let mut scores = Vec::new();
    let mut best = (f64::MIN, 0, 0);
    for y in 0..wh - bh {
        for x in 0..ww - bw {
            let s = boxed(x, y);
            scores.push(s);
            if s > best.0 {
                best = (s, x, y);
            }
        }
    }
    let (score, bx, by) = best;
    if score <= 0.0 {
        return None;
    }
    // The box's centre of shading steps.
    let (mut mx, mut my, mut m) = (0.0, 0.0, 0.0);
    for y in by..by + bh {
        for x in bx..bx + bw {
            let g = grad[y * ww + x];
            mx += g * (x as f64 + 0.5);
            my += g * (y as f64 + 0.5);
            m += g;
        }
    }
    let mid = scores.len() / 2;
    let median = *scores.select_nth_unstable_by(mid, f64::total_cmp).1;
    Some(Ear {
        at: Point2::new(x0 as f64 + mx / m, y0 as f64 + my / m),
        contrast: score / median.max(1e-9),
    })
}

/// A colour's log ratios of red and of blue to green (0..255 a channel).
fn chroma(p: [f64; 3]) -> [f64; 2] {
    let l = |c: f64| (c + 1.0).ln();
    [l(p[0]) - l(p[1]), l(p[2]) - l(p[1])]
}

/// The [`chroma`] of the cheek's mean colour ([`CHEEK`]: its pixels
/// inside the person) of the head whose nose tip is at `nose`.
fn cheek_chroma(
    img: &RgbImage,
    shape: &Silhouette,
    nose: Point2<f64>,
    forward: f64,
    depth: f64,
) -> Option<[f64; 2]> {
    let [behind, below, side] = CHEEK.map(|k| k * depth);
    let (cx, cy) = (nose.x - forward * behind, nose.y + below);
    let (x0, y0) = (
        (cx - side / 2.0).max(0.0) as usize,
        (cy - side / 2.0).max(0.0) as usize,
    );
    let (mut sum, mut n) = ([0.0; 3], 0usize);
    for y in y0..((cy + side / 2.0).max(0.0) as usize).min(shape.height) {
        for x in x0..((cx + side / 2.0).max(0.0) as usize).min(shape.width) {
            if shape.inside[y * shape.width + x] {
                let p = img.get_pixel(x as u32, y as u32).0;
                for k in 0..3 {
                    sum[k] += f64::from(p[k]);
                }
                n += 1;
            }
        }
    }
    (n >= 16).then(|| chroma(sum.map(|v| v / n as f64)))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A head facing `+x`: a grey disc whose shading falls smoothly from
    /// left to right, its nose tip at (700, 400), 500 pixels deep; with
    /// `folds`, a patch of dark and light stripes centred at `ear`; with
    /// `hair`, speckled all over.
    fn head(folds: bool, hair: bool, ear: Point2<f64>) -> (RgbImage, Silhouette) {
        let (w, h) = (800usize, 800usize);
        let inside: Vec<bool> = (0..w * h)
            .map(|i| {
                let (x, y) = ((i % w) as f64, (i / w) as f64);
                (x - 450.0).hypot(y - 400.0) < 260.0
            })
            .collect();
        let img = RgbImage::from_fn(w as u32, h as u32, |x, y| {
            let (fx, fy) = (f64::from(x), f64::from(y));
            let mut v = 120.0 + 0.1 * fx;
            let d = Point2::new(fx, fy) - ear;
            if folds && d.x.abs() < 30.0 && d.y.abs() < 60.0 && (y / 6) % 2 == 0 {
                v -= 50.0;
            }
            // Strands: a hash of the pixel, dark or light.
            if hair && (x.wrapping_mul(7919) ^ y.wrapping_mul(104_729)) % 5 < 2 {
                v -= 50.0;
            }
            image::Rgb([v as u8; 3])
        });
        (
            img,
            Silhouette {
                width: w,
                height: h,
                inside,
                stray: 0.0,
            },
        )
    }

    #[test]
    fn hair_shaded_in_steps_more_than_the_ear_is_not_taken_for_it() {
        // Brown skin shaded smoothly, an ear's folds at `at` in the skin's
        // own hue, and blond hair above and behind it in stronger stripes.
        let (w, h) = (800usize, 800usize);
        let at = Point2::new(400.0, 375.0);
        let inside: Vec<bool> = (0..w * h)
            .map(|i| ((i % w) as f64 - 450.0).hypot((i / w) as f64 - 400.0) < 260.0)
            .collect();
        let hue = [1.0, 0.65, 0.45];
        let img = RgbImage::from_fn(w as u32, h as u32, |x, y| {
            let (fx, fy) = (f64::from(x), f64::from(y));
            let stripe = (y / 6) % 2 == 0;
            if fx < 340.0 && fy < 330.0 {
                let v = if stripe { 0.55 } else { 1.0 };
                return image::Rgb([200.0, 170.0, 110.0].map(|c| (c * v) as u8));
            }
            let mut v = 120.0 + 0.1 * fx;
            let d = Point2::new(fx, fy) - at;
            if d.x.abs() < 30.0 && d.y.abs() < 60.0 && stripe {
                v -= 50.0;
            }
            image::Rgb(hue.map(|c| (c * v) as u8))
        });
        let shape = Silhouette {
            width: w,
            height: h,
            inside,
            stray: 0.0,
        };
        let ear = find_ear(&img, &shape, Point2::new(700.0, 400.0), 1.0, 500.0).unwrap();
        assert!((ear.at - at).norm() < 10.0, "{} against {at}", ear.at);
        assert!(
            ear.contrast > crate::profile::MIN_EAR_CONTRAST,
            "{}",
            ear.contrast
        );
    }

    #[test]
    fn the_ear_is_where_the_side_of_the_head_is_shaded_in_steps() {
        let nose = Point2::new(700.0, 400.0);
        // 0.6 head depths behind the nose tip, 0.05 above it.
        let at = Point2::new(400.0, 375.0);
        let (img, shape) = head(true, false, at);
        let ear = find_ear(&img, &shape, nose, 1.0, 500.0).unwrap();
        assert!((ear.at - at).norm() < 8.0, "{} against {at}", ear.at);
        assert!(ear.contrast > 10.0, "{}", ear.contrast);
        // A smooth side (hair-free but earless), or hair over the ear and
        // all round it: nothing stands out, and the ear is not taken.
        for hair in [false, true] {
            let (img, shape) = head(hair, hair, at);
            let none = find_ear(&img, &shape, nose, 1.0, 500.0).unwrap();
            assert!(
                none.contrast < crate::profile::MIN_EAR_CONTRAST,
                "hair {hair}: {}",
                none.contrast
            );
        }
    }
}
