//! Smoothing and filling on a grid of texels: a box blur (three passes
//! approach a Gaussian) and the push-pull fill of what no photo gave.
use rayon::prelude::*;

/// Blurs the `w` x `h` grid `values` in place by three box passes of
/// `radius` along each axis (cells past the edge count as zero).
pub(crate) fn blur(values: &mut [f32], w: usize, h: usize, radius: usize) {
    let mut line = Vec::new();
    for _ in 0..3 {
        for y in 0..h {
            box_line(&mut values[y * w..(y + 1) * w], radius, &mut line);
        }
        box_columns(values, w, h, radius, &mut line);
    }
}

/// [`box_line`] down every column of the `w` x `h` grid `v` at once, a row
/// at a time (the same sums in the same order, without gathering columns).
fn box_columns(v: &mut [f32], w: usize, h: usize, radius: usize, scratch: &mut Vec<f32>) {
    scratch.clear();
    scratch.extend_from_slice(v);
    let norm = 1.0 / (2 * radius + 1) as f32;
    let mut sum = vec![0.0f32; w];
    for row in scratch[..radius.min(h) * w].chunks_exact(w) {
        for (s, &r) in sum.iter_mut().zip(row) {
            *s += r;
        }
    }
    for y in 0..h {
        if y + radius < h {
            let ahead = &scratch[(y + radius) * w..(y + radius + 1) * w];
            for (s, &r) in sum.iter_mut().zip(ahead) {
                *s += r;
            }
        }
        for (o, &s) in v[y * w..(y + 1) * w].iter_mut().zip(&sum) {
            *o = s * norm;
        }
        if y >= radius {
            let behind = &scratch[(y - radius) * w..(y - radius + 1) * w];
            for (s, &r) in sum.iter_mut().zip(behind) {
                *s -= r;
            }
        }
    }
}

/// A running-sum box filter of half-width `radius` along one line.
fn box_line(v: &mut [f32], radius: usize, scratch: &mut Vec<f32>) {
    let n = v.len();
    scratch.clear();
    scratch.extend_from_slice(v);
    let norm = 1.0 / (2 * radius + 1) as f32;
    let mut sum: f32 = scratch[..radius.min(n)].iter().sum();
    for i in 0..n {
        if i + radius < n {
            sum += scratch[i + radius];
        }
        v[i] = sum * norm;
        if i >= radius {
            sum -= scratch[i - radius];
        }
    }
}

/// Fills every texel of the `w` x `h` grid `colour` whose `known` flag is
/// false from the known ones around it: averages of ever coarser cells
/// (push), each texel then taking the next coarser level's value where it
/// had none (pull).
pub(crate) fn push_pull(colour: &mut [[f32; 3]], known: &[bool], w: usize, h: usize) {
    let weight: Vec<f32> = known.iter().map(|&k| if k { 1.0 } else { 0.0 }).collect();
    if !weight.iter().any(|&k| k > 0.0) {
        return;
    }
    fill_level(colour, &weight, w, h);
}

/// Fills `colour` (`w` x `h`) where its `weight` is short of 1 from ever
/// coarser levels, keeping that share of its own.
pub(crate) fn fill_level(colour: &mut [[f32; 3]], weight: &[f32], w: usize, h: usize) {
    if w <= 1 && h <= 1 {
        return;
    }
    let (cw, ch) = (w.div_ceil(2), h.div_ceil(2));
    // Push: each coarse cell the weighted mean of its (up to) four texels.
    let mut coarse = vec![[0.0f32; 3]; cw * ch];
    let mut coarse_weight = vec![0.0f32; cw * ch];
    coarse
        .par_chunks_mut(cw)
        .zip(coarse_weight.par_chunks_mut(cw))
        .enumerate()
        .for_each(|(cy, (coarse, coarse_weight))| {
            for y in 2 * cy..(2 * cy + 2).min(h) {
                for x in 0..w {
                    let (c, wk) = (colour[y * w + x], weight[y * w + x]);
                    coarse_weight[x / 2] += wk;
                    for i in 0..3 {
                        coarse[x / 2][i] += wk * c[i];
                    }
                }
            }
            normalise(coarse, coarse_weight);
        });
    if coarse_weight.iter().any(|&v| v < 1.0) {
        fill_level(&mut coarse, &coarse_weight, cw, ch);
    }
    // Pull: a texel short of full weight is topped up from the coarser
    // level, interpolated between the four nearest coarse cells.
    let columns = Along::columns(w, cw, 2);
    colour
        .par_chunks_mut(w)
        .zip(weight.par_chunks(w))
        .enumerate()
        .for_each(|(y, (colour, weight))| {
            if weight.iter().all(|&wk| wk >= 1.0) {
                return;
            }
            let row = row_at(&coarse, cw, ch, (y as f32 + 0.5) / 2.0);
            for x in 0..w {
                let wk = weight[x].min(1.0);
                if wk >= 1.0 {
                    continue;
                }
                let up = columns[x].of(&row);
                for i in 0..3 {
                    colour[x][i] = wk * colour[x][i] + (1.0 - wk) * up[i];
                }
            }
        });
}

/// Sums of weighted colours and their weights, as the weighted means and
/// weights of at most 1.
pub(crate) fn normalise(colour: &mut [[f32; 3]], weight: &mut [f32]) {
    for (c, w) in colour.iter_mut().zip(weight) {
        if *w > 0.0 {
            for v in c.iter_mut() {
                *v /= *w;
            }
            *w = w.min(1.0);
        }
    }
}

/// The grid `g` (`w` x `h` cells) interpolated at row `y` (cell units,
/// clamped): one value per column, for [`Along`] to interpolate across.
pub(crate) fn row_at(g: &[[f32; 3]], w: usize, h: usize, y: f32) -> Vec<[f32; 3]> {
    let fy = (y - 0.5).clamp(0.0, (h - 1) as f32);
    let y0 = fy as usize;
    let y1 = (y0 + 1).min(h - 1);
    let ty = fy - y0 as f32;
    let (top, bottom) = (&g[y0 * w..(y0 + 1) * w], &g[y1 * w..(y1 + 1) * w]);
    top.iter()
        .zip(bottom)
        .map(|(&t, &b)| lerp(t, b, ty))
        .collect()
}

/// Where `x` (cell units, clamped) falls across a row of `w` cells.
#[derive(Clone, Copy)]
pub(crate) struct Along {
    x0: usize,
    x1: usize,
    t: f32,
}

impl Along {
    /// Where each of `n` texel columns falls across a row of `w` cells of
    /// `per` texels each.
    pub(crate) fn columns(n: usize, w: usize, per: usize) -> Vec<Along> {
        (0..n)
            .map(|x| Along::new(w, (x as f32 + 0.5) / per as f32))
            .collect()
    }

    pub(crate) fn new(w: usize, x: f32) -> Along {
        let fx = (x - 0.5).clamp(0.0, (w - 1) as f32);
        let x0 = fx as usize;
        Along {
            x0,
            x1: (x0 + 1).min(w - 1),
            t: fx - x0 as f32,
        }
    }

    /// The row's value there.
    pub(crate) fn of(self, row: &[[f32; 3]]) -> [f32; 3] {
        lerp(row[self.x0], row[self.x1], self.t)
    }
}

/// `a` to `b` by `t`, per channel (written out: an array's `map` or
/// `from_fn` closure is not always inlined in the texture's loops, and a
/// call per texel costs a tenth of the texture's time).
#[inline]
pub(crate) fn lerp(a: [f32; 3], b: [f32; 3], t: f32) -> [f32; 3] {
    [
        a[0] * (1.0 - t) + b[0] * t,
        a[1] * (1.0 - t) + b[1] * t,
        a[2] * (1.0 - t) + b[2] * t,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn push_pull_fills_between_two_colours_smoothly() {
        let (w, h) = (16, 4);
        let mut colour = vec![[0.0; 3]; w * h];
        let mut known = vec![false; w * h];
        for y in 0..h {
            colour[y * w] = [1.0, 0.0, 0.0];
            colour[y * w + w - 1] = [0.0, 0.0, 1.0];
            known[y * w] = true;
            known[y * w + w - 1] = true;
        }
        push_pull(&mut colour, &known, w, h);
        assert_eq!(colour[0], [1.0, 0.0, 0.0], "known texels are kept");
        let red: Vec<f32> = (0..w).map(|x| colour[w + x][0]).collect();
        assert!(
            red.windows(2).all(|p| p[1] <= p[0] + 1e-6),
            "red falls left to right: {red:?}"
        );
        assert!(red[w / 2] > 0.2 && red[w / 2] < 0.8, "{red:?}");
    }

    #[test]
    fn the_columns_blur_as_each_column_would_alone() {
        let (w, h) = (13, 29);
        let grid: Vec<f32> = (0..w * h)
            .map(|k| ((k * 7919) % 101) as f32 / 7.0)
            .collect();
        for radius in [1, 2, 5, 40] {
            let mut together = grid.clone();
            box_columns(&mut together, w, h, radius, &mut Vec::new());
            for x in 0..w {
                let mut column: Vec<f32> = (0..h).map(|y| grid[y * w + x]).collect();
                box_line(&mut column, radius, &mut Vec::new());
                let got: Vec<f32> = (0..h).map(|y| together[y * w + x]).collect();
                assert_eq!(got, column, "column {x}, radius {radius}");
            }
        }
    }

    #[test]
    fn blur_keeps_a_constant_inside() {
        let (w, h) = (32, 32);
        let mut v = vec![2.0; w * h];
        blur(&mut v, w, h, 3);
        assert!((v[16 * w + 16] - 2.0).abs() < 1e-5);
    }
}
