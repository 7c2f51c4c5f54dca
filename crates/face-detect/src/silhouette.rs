//! The person's outline in a profile photo: the background is what joins
//! the photo's border through small colour steps (a wall, a gradient, a
//! sky), the person the largest region left; and its front edge, row by
//! row, the curve whose bumps and hollows are the nose, lips and chin.
use image::RgbImage;

/// A pixel this far (RGB distance, 0..255 a channel) from the background's
/// colour at its place is the person, at the least; more where the
/// background itself varies more about its fitted colour.
const MIN_CONTRAST: f64 = 18.0;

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
    /// background; the pixels of a person who touches them are dropped as
    /// outliers), the largest connected region kept. Each pixel is judged on
    /// its own, so skin as dark as the background at the head's rim costs
    /// that rim, not the whole head.
    pub fn of(img: &RgbImage) -> Silhouette {
        let (w, h) = (img.width() as usize, img.height() as usize);
        let colour = |x: usize, y: usize| -> [f64; 3] {
            let i = 3 * (y * w + x);
            std::array::from_fn(|k| f64::from(img.as_raw()[i + k]))
        };
        let background = Background::fit(w, h, &colour);
        let threshold = MIN_CONTRAST.max(4.0 * background.spread);
        let mut foreground = vec![false; w * h];
        for (y, (row, out)) in img
            .as_raw()
            .chunks_exact(3 * w)
            .zip(foreground.chunks_exact_mut(w))
            .enumerate()
        {
            let along = background.along_row(y, h);
            for (x, (c, f)) in row.chunks_exact(3).zip(out).enumerate() {
                let u = x as f64 / w as f64;
                let miss: f64 = (0..3)
                    .map(|k| {
                        let [a, b, q] = along[k];
                        (f64::from(c[k]) - (a + u * (b + u * q))).powi(2)
                    })
                    .sum();
                *f = miss > threshold * threshold;
            }
        }
        // The largest region that is not background.
        let mut label = vec![u32::MAX; w * h];
        let mut stack = Vec::new();
        let (mut best, mut best_size) = (u32::MAX, 0usize);
        let mut sizes = Vec::new();
        let mut next = 0u32;
        for start in 0..w * h {
            if !foreground[start] || label[start] != u32::MAX {
                continue;
            }
            let mut size = 0;
            stack.push((start, start % w));
            label[start] = next;
            while let Some((i, x)) = stack.pop() {
                size += 1;
                for (ok, j, xj) in [
                    (x > 0, i.wrapping_sub(1), x.wrapping_sub(1)),
                    (x + 1 < w, i + 1, x + 1),
                    (i >= w, i.wrapping_sub(w), x),
                    (i + w < w * h, i + w, x),
                ] {
                    if ok && foreground[j] && label[j] == u32::MAX {
                        label[j] = next;
                        stack.push((j, xj));
                    }
                }
            }
            if size > best_size {
                (best, best_size) = (next, size);
            }
            sizes.push(size);
            next += 1;
        }
        // A thing is a region of some size: the specks a noisy photo's
        // grain leaves past the threshold are not.
        let thing = (best_size as f64 * MIN_THING) as usize;
        let stray: usize = sizes.iter().filter(|&&n| n >= thing.max(1)).sum::<usize>() - best_size;
        Silhouette {
            width: w,
            height: h,
            inside: label
                .iter()
                .map(|&l| best != u32::MAX && l == best)
                .collect(),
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
        let mut fit = Background {
            coefficients: [[0.0; 6]; 3],
            spread: 0.0,
        };
        // Least squares, then again without the samples far off the first
        // fit (a person touching the border).
        for _ in 0..3 {
            let mut ata = nalgebra::SMatrix::<f64, 6, 6>::zeros();
            let mut atb = [nalgebra::SVector::<f64, 6>::zeros(); 3];
            for &(x, y) in &samples {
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
            let mut misses: Vec<f64> = samples
                .iter()
                .map(|&(x, y)| fit.miss(x, y, w, h, colour))
                .collect();
            misses.sort_by(f64::total_cmp);
            let median = misses.get(misses.len() / 2).copied().unwrap_or(0.0);
            fit.spread = median * 1.4826;
            let keep = (3.0 * median).max(6.0);
            let before = samples.len();
            samples.retain(|&(x, y)| fit.miss(x, y, w, h, colour) <= keep);
            if samples.len() == before || samples.len() < 12 {
                break;
            }
        }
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
