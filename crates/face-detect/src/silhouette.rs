//! The person's outline in a profile photo: the background is what joins
//! the photo's border through small colour steps (a wall, a gradient, a
//! sky), the person the largest region left; and its front edge, row by
//! row, the curve whose bumps and hollows are the nose, lips and chin.
use image::RgbImage;

use crate::mean_colour::MeanColour;

/// A pixel this far (RGB distance, 0..255 a channel) from the background's
/// colour at its place is the person, at the least; more where the
/// background itself varies more about its fitted colour.
const MIN_CONTRAST: f64 = 18.0;

/// A shadow on the background keeps at least this share of its light (a
/// room's ambient light), and its colour: darker than this, or unlike
/// the background's colour by more than [`SHADE_CHROMA`], a pixel is no
/// shadow.
const MIN_SHADE: f64 = 0.3;

/// How far a shadow's colour may lie from the background's darkened (the
/// distance from the background's colour scaled to the pixel's brightness,
/// over that colour's length: about the angle between the two, in radians).
/// Skin is warmer than a wall of any paint but one of its own colour
/// (light skin on a beige wall, about 0.1), dark hair darker.
const SHADE_CHROMA: f64 = 0.04;

/// The half side of the box whose mean colour judges a pixel a shadow
/// (work pixels), beside its own colour within twice [`SHADE_CHROMA`]: the
/// box so that grain does not make a shadow a thing, the pixel's own so
/// that a person's rim pixel, whose box holds the wall, is not taken.
const SHADE_BOX: usize = 2;

/// A shadow's lightness (as a share of the wall's light) varies by less
/// than this standard deviation over it; a person of the wall's hue,
/// shaded by the head's shape, more.
const MAX_SHADOW_SD: f64 = 0.05;

/// A region standing out of the background that is smaller than this share
/// of the person's is a speck of the photo's grain, not a thing in the room.
const MIN_THING: f64 = 0.002;

/// A person's region: `inside[y * width + x]`.
pub struct Silhouette {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Whether each pixel is the person.
    pub inside: Vec<bool>,
    /// What else stands out of the background (the regions unlike it
    /// besides the person's, specks left out), as a share of the person's
    /// area: about 0 against a plain wall, a third and more in front of a
    /// room's things.
    pub stray: f64,
}

impl Silhouette {
    /// The person in `img`: the pixels unlike the background, whose colour
    /// is a smooth quadratic across the photo fitted to the top row and the
    /// upper half of the side columns (where a portrait shows the
    /// background; the pixels of a person or a shadow that touch them are
    /// dropped as outliers), the largest connected region kept. Each pixel
    /// is judged on its own, so skin as dark as the background at the
    /// head's rim costs that rim, not the whole head. A shadow on the
    /// background is background: a region of the background's colour
    /// evenly darker (`shade`, `MAX_SHADOW_SD`), with the person's rim
    /// beside it given back (`with_rim`).
    pub fn of(img: &RgbImage) -> Silhouette {
        let (w, h) = (img.width() as usize, img.height() as usize);
        let colour = |x: usize, y: usize| -> [f64; 3] {
            let i = 3 * (y * w + x);
            std::array::from_fn(|k| f64::from(img.as_raw()[i + k]))
        };
        let background = Background::fit(w, h, &colour);
        let threshold = MIN_CONTRAST.max(4.0 * background.spread);
        // Unlike the background (`unlike`), and of those, how light the
        // ones are that look like the background in shadow (else NaN): by
        // their own colour, then by the mean colour about them, which is
        // summed only over where the first test holds.
        let mut unlike = vec![false; w * h];
        let mut light = vec![f64::NAN; w * h];
        let mut walls = Vec::new();
        let (mut lo, mut hi) = ([usize::MAX; 2], [0; 2]);
        for (y, ((row, out), shaded)) in img
            .as_raw()
            .chunks_exact(3 * w)
            .zip(unlike.chunks_exact_mut(w))
            .zip(light.chunks_exact_mut(w))
            .enumerate()
        {
            let along = background.along_row(y, h);
            for (x, ((c, f), l)) in row.chunks_exact(3).zip(out).zip(shaded).enumerate() {
                let u = x as f64 / w as f64;
                let wall: [f64; 3] = along.map(|[a, b, q]| a + u * (b + u * q));
                let miss: f64 = (0..3).map(|k| (f64::from(c[k]) - wall[k]).powi(2)).sum();
                let own: [f64; 3] = std::array::from_fn(|k| f64::from(c[k]));
                *f = miss > threshold * threshold;
                if *f && let Some(s) = shade(own, wall, 2.0 * SHADE_CHROMA) {
                    *l = s;
                    walls.push((x, y, wall));
                    (lo, hi) = ([lo[0].min(x), lo[1].min(y)], [hi[0].max(x), hi[1].max(y)]);
                }
            }
        }
        if !walls.is_empty() {
            let from = lo.map(|v| v.saturating_sub(SHADE_BOX));
            let to = [
                (hi[0] + SHADE_BOX).min(w - 1),
                (hi[1] + SHADE_BOX).min(h - 1),
            ];
            let mean = MeanColour::new(img, from, to, SHADE_BOX);
            for (x, y, wall) in walls {
                if shade(mean.at(x, y), wall, SHADE_CHROMA).is_none() {
                    light[y * w + x] = f64::NAN;
                }
            }
        }
        // A shadow is the wall evenly darker: a region of shadow-like pixels
        // whose lightness varies more is a person of the wall's hue, shaded.
        let shaded: Vec<bool> = light.iter().map(|l| !l.is_nan()).collect();
        let (patches, count) = regions(&shaded, w);
        let mut sums = vec![[0.0; 2]; count.len()];
        for (&p, &l) in patches.iter().zip(&light) {
            if p != u32::MAX {
                let s = &mut sums[p as usize];
                *s = [s[0] + l, s[1] + l * l];
            }
        }
        let even: Vec<bool> = (sums.iter().zip(&count))
            .map(|([a, b], &n)| {
                let n = n as f64;
                (b / n - (a / n).powi(2)).max(0.0).sqrt() <= MAX_SHADOW_SD
            })
            .collect();
        let foreground: Vec<bool> = (unlike.iter().zip(&patches))
            .map(|(&u, &p)| u && (p == u32::MAX || !even[p as usize]))
            .collect();
        // The largest region that is not background.
        let (label, sizes) = regions(&foreground, w);
        let (best, best_size) = (sizes.iter().enumerate())
            .max_by_key(|&(k, &n)| (n, std::cmp::Reverse(k)))
            .map_or((u32::MAX, 0), |(k, &n)| (k as u32, n));
        // A thing is a region of some size: the specks a noisy photo's
        // grain leaves past the threshold are not.
        let thing = (best_size as f64 * MIN_THING) as usize;
        let stray: usize = sizes.iter().filter(|&&n| n >= thing.max(1)).sum::<usize>() - best_size;
        let region: Vec<bool> = label
            .iter()
            .map(|&l| best != u32::MAX && l == best)
            .collect();
        Silhouette {
            width: w,
            height: h,
            inside: with_rim(&region, &unlike, w),
            stray: stray as f64 / best_size.max(1) as f64,
        }
    }

    /// The pixels of the person, counted.
    pub fn area(&self) -> usize {
        self.inside.iter().filter(|&&i| i).count()
    }

    /// The person's edge on each row, towards `+x` (`forward` true) or
    /// `-x`: the outermost inside pixel's outer side (pixels), or `None`
    /// for a row without the person.
    pub fn edge(&self, forward: bool) -> Vec<Option<f64>> {
        (0..self.height)
            .map(|y| {
                let row = &self.inside[y * self.width..(y + 1) * self.width];
                if forward {
                    row.iter().rposition(|&i| i).map(|x| x as f64 + 1.0)
                } else {
                    row.iter().position(|&i| i).map(|x| x as f64)
                }
            })
            .collect()
    }

    /// The first row with the person.
    pub fn top(&self) -> Option<usize> {
        (0..self.height)
            .find(|&y| self.inside[y * self.width..(y + 1) * self.width].contains(&true))
    }
}

/// The 4-connected regions of `mask` (`width` wide): each pixel's region
/// (`u32::MAX` outside the mask), and each region's size.
fn regions(mask: &[bool], width: usize) -> (Vec<u32>, Vec<usize>) {
    let n = mask.len();
    let mut label = vec![u32::MAX; n];
    let (mut stack, mut sizes) = (Vec::new(), Vec::new());
    for start in 0..n {
        if !mask[start] || label[start] != u32::MAX {
            continue;
        }
        let next = sizes.len() as u32;
        let mut size = 0;
        stack.push((start, start % width));
        label[start] = next;
        while let Some((i, x)) = stack.pop() {
            size += 1;
            for (ok, j, xj) in [
                (x > 0, i.wrapping_sub(1), x.wrapping_sub(1)),
                (x + 1 < width, i + 1, x + 1),
                (i >= width, i.wrapping_sub(width), x),
                (i + width < n, i + width, x),
            ] {
                if ok && mask[j] && label[j] == u32::MAX {
                    label[j] = next;
                    stack.push((j, xj));
                }
            }
        }
        sizes.push(size);
    }
    (label, sizes)
}

/// `region` with the pixels of `unlike` within [`SHADE_BOX`] of it (both
/// `width` wide): the person's rim, where a pixel of the wall blended with
/// the darker edge of the skin looks like a shadow, given back.
fn with_rim(region: &[bool], unlike: &[bool], width: usize) -> Vec<bool> {
    let height = region.len() / width.max(1);
    let reach = SHADE_BOX as isize;
    // Within `reach` steps across and down of a pixel of `region`.
    let near = |i: usize| {
        let (x, y) = ((i % width) as isize, (i / width) as isize);
        (-reach..=reach).any(|dy| {
            let across = reach - dy.abs();
            (-across..=across).any(|dx| {
                let (a, b) = (x + dx, y + dy);
                (0..width as isize).contains(&a)
                    && (0..height as isize).contains(&b)
                    && region[b as usize * width + a as usize]
            })
        })
    };
    (0..region.len())
        .map(|i| region[i] || (unlike[i] && near(i)))
        .collect()
}

/// How light `colour` is against the background's `wall` colour, where it
/// is that colour in shadow: as light as [`MIN_SHADE`] or lighter, and its
/// colour within `chroma` (as [`SHADE_CHROMA`]).
fn shade(colour: [f64; 3], wall: [f64; 3], chroma: f64) -> Option<f64> {
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let length = dot(wall, wall);
    if length <= 0.0 {
        return None;
    }
    let light = dot(colour, wall) / length;
    let off: [f64; 3] = std::array::from_fn(|k| colour[k] - light * wall[k]);
    ((MIN_SHADE..1.0).contains(&light) && dot(off, off).sqrt() <= chroma * light * length.sqrt())
        .then_some(light)
}

/// The background's colour: per channel a quadratic in the position
/// (scaled to 0..1), and how far the samples it was fitted to lie from it.
struct Background {
    coefficients: [[f64; 6]; 3],
    spread: f64,
}

impl Background {
    fn terms(u: f64, v: f64) -> [f64; 6] {
        [1.0, u, v, u * u, u * v, v * v]
    }

    fn fit(w: usize, h: usize, colour: &dyn Fn(usize, usize) -> [f64; 3]) -> Background {
        let step = (w.max(h) / 200).max(1);
        let mut samples: Vec<(usize, usize)> = (0..w).step_by(step).map(|x| (x, 0)).collect();
        for y in (0..h / 2).step_by(step) {
            samples.push((0, y));
            samples.push((w - 1, y));
        }
        // Trimmed least squares from the samples' median colour: each round
        // fits the samples that lie near the last fit, so that those of a
        // person or a shadow on the border are left out, however they would
        // bend a fit to all.
        let median_of = |mut v: Vec<f64>| {
            v.sort_by(f64::total_cmp);
            v.get(v.len() / 2).copied().unwrap_or(0.0)
        };
        let mut fit = Background {
            coefficients: std::array::from_fn(|k| {
                let mut c = [0.0; 6];
                c[0] = median_of(samples.iter().map(|&(x, y)| colour(x, y)[k]).collect());
                c
            }),
            spread: 0.0,
        };
        let mut kept: Vec<bool> = Vec::new();
        for _ in 0..10 {
            let misses: Vec<f64> = (samples.iter())
                .map(|&(x, y)| fit.miss(x, y, w, h, colour))
                .collect();
            let keep = (3.0 * median_of(misses.clone())).max(6.0);
            let now: Vec<bool> = misses.iter().map(|&m| m <= keep).collect();
            if now == kept || now.iter().filter(|&&k| k).count() < 12 {
                break;
            }
            kept = now;
            let mut ata = nalgebra::SMatrix::<f64, 6, 6>::zeros();
            let mut atb = [nalgebra::SVector::<f64, 6>::zeros(); 3];
            for (&(x, y), _) in samples.iter().zip(&kept).filter(|(_, k)| **k) {
                let t = nalgebra::SVector::<f64, 6>::from(Self::terms(
                    x as f64 / w as f64,
                    y as f64 / h as f64,
                ));
                ata += t * t.transpose();
                let c = colour(x, y);
                for k in 0..3 {
                    atb[k] += t * c[k];
                }
            }
            let Some(inverse) =
                (ata + nalgebra::SMatrix::<f64, 6, 6>::identity() * 1e-9).try_inverse()
            else {
                break;
            };
            fit.coefficients = atb.map(|b| (inverse * b).into());
        }
        let inliers = (samples.iter().zip(&kept))
            .filter(|(_, k)| **k)
            .map(|(&(x, y), _)| fit.miss(x, y, w, h, colour))
            .collect();
        fit.spread = median_of(inliers) * 1.4826;
        fit
    }

    /// Along row `y` of `h`, per channel, the colour as a quadratic in the
    /// column (scaled to 0..1): its constant, linear and square terms.
    fn along_row(&self, y: usize, h: usize) -> [[f64; 3]; 3] {
        let v = y as f64 / h as f64;
        self.coefficients
            .map(|[c, cu, cv, cuu, cuv, cvv]| [c + v * (cv + v * cvv), cu + v * cuv, cuu])
    }

    fn at(&self, x: usize, y: usize, w: usize, h: usize) -> [f64; 3] {
        let t = Self::terms(x as f64 / w as f64, y as f64 / h as f64);
        self.coefficients
            .map(|c| c.iter().zip(&t).map(|(a, b)| a * b).sum())
    }

    fn miss(
        &self,
        x: usize,
        y: usize,
        w: usize,
        h: usize,
        colour: &dyn Fn(usize, usize) -> [f64; 3],
    ) -> f64 {
        let (c, b) = (colour(x, y), self.at(x, y, w, h));
        (0..3).map(|k| (c[k] - b[k]).powi(2)).sum::<f64>().sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Rgb;

    /// A 300 x 400 peach wall with a disc (the "person") shaded from
    /// `lit` on its left to `dark` on its right in the wall's own hue, and a
    /// patch the wall `shadow` times as light.
    fn wall_with(lit: f64, dark: f64, shadow: f64) -> RgbImage {
        let wall = [230.0, 200.0, 175.0];
        RgbImage::from_fn(300, 400, |x, y| {
            let (dx, dy) = (x as f64 - 150.0, y as f64 - 200.0);
            let k = if dx.hypot(dy) < 80.0 {
                lit + (dark - lit) * (dx + 80.0) / 160.0
            } else if (20..60).contains(&x) && (300..380).contains(&y) {
                shadow
            } else {
                1.0
            };
            Rgb(wall.map(|c| (c * k).round() as u8))
        })
    }

    #[test]
    fn an_even_shadow_is_wall_and_a_shaded_person_of_the_wall_s_hue_is_not() {
        let s = Silhouette::of(&wall_with(0.9, 0.4, 0.6));
        let at = |x: usize, y: usize| s.inside[y * s.width + x];
        // The disc is the person, left to right.
        assert!(at(80, 200) && at(150, 200) && at(220, 200));
        // The shadow is neither the person nor a thing beside it.
        assert!(!at(40, 340));
        assert!(s.stray < 0.01, "{}", s.stray);
        // Without the shading the disc would be an even shadow too: then
        // there is no person (a flat patch darker than the wall, no more).
        let flat = Silhouette::of(&wall_with(0.6, 0.6, 0.6));
        assert_eq!(flat.area(), 0);
    }
}
