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
        let mut column = vec![0.0; h];
        for x in 0..w {
            for y in 0..h {
                column[y] = values[y * w + x];
            }
            box_line(&mut column, radius, &mut line);
            for y in 0..h {
                values[y * w + x] = column[y];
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

fn fill_level(colour: &mut [[f32; 3]], weight: &[f32], w: usize, h: usize) {
    if w <= 1 && h <= 1 {
        return;
    }
    let (cw, ch) = (w.div_ceil(2), h.div_ceil(2));
    let mut coarse = vec![[0.0f32; 3]; cw * ch];
    let mut coarse_weight = vec![0.0f32; cw * ch];
    for y in 0..h {
        for x in 0..w {
            let k = y * w + x;
            let c = (y / 2) * cw + x / 2;
            let wk = weight[k];
            coarse_weight[c] += wk;
            for i in 0..3 {
                coarse[c][i] += wk * colour[k][i];
            }
        }
    }
    for (c, wc) in coarse.iter_mut().zip(&mut coarse_weight) {
        if *wc > 0.0 {
            for v in c.iter_mut() {
                *v /= *wc;
            }
            *wc = wc.min(1.0);
        }
    }
    if coarse_weight.iter().any(|&v| v < 1.0) {
        fill_level(&mut coarse, &coarse_weight, cw, ch);
    }
    // Pull: a texel short of full weight is topped up from the coarser
    // level, interpolated between the four nearest coarse cells.
    colour
        .par_chunks_mut(w)
        .zip(weight.par_chunks(w))
        .enumerate()
        .for_each(|(y, (colour, weight))| {
            for x in 0..w {
                let wk = weight[x].min(1.0);
                if wk >= 1.0 {
                    continue;
                }
                let up = bilinear(
                    &coarse,
                    cw,
                    ch,
                    (x as f32 + 0.5) / 2.0,
                    (y as f32 + 0.5) / 2.0,
                );
                for i in 0..3 {
                    colour[x][i] = wk * colour[x][i] + (1.0 - wk) * up[i];
                }
            }
        });
}

/// The grid `g` (`w` x `h` cells, values at cell centres) at `(x, y)` in
/// cell units, clamped at the edges.
pub(crate) fn bilinear(g: &[[f32; 3]], w: usize, h: usize, x: f32, y: f32) -> [f32; 3] {
    let fx = (x - 0.5).clamp(0.0, (w - 1) as f32);
    let fy = (y - 0.5).clamp(0.0, (h - 1) as f32);
    let (x0, y0) = (fx as usize, fy as usize);
    let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
    let (tx, ty) = (fx - x0 as f32, fy - y0 as f32);
    let mut out = [0.0; 3];
    for (i, o) in out.iter_mut().enumerate() {
        let top = g[y0 * w + x0][i] * (1.0 - tx) + g[y0 * w + x1][i] * tx;
        let bottom = g[y1 * w + x0][i] * (1.0 - tx) + g[y1 * w + x1][i] * tx;
        *o = top * (1.0 - ty) + bottom * ty;
    }
    out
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
    fn blur_keeps_a_constant_inside() {
        let (w, h) = (32, 32);
        let mut v = vec![2.0; w * h];
        blur(&mut v, w, h, 3);
        assert!((v[16 * w + 16] - 2.0).abs() < 1e-5);
    }
}
