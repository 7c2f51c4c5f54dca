//! The head seen by one camera: the depth of the nearest surface at each
//! pixel of a reduced copy of the photo, and a weight that fades to zero
//! towards the head's silhouette and the photo's border (where a small error
//! of the fitted shape would sample the background).
use nalgebra::Point3;

use super::atlas::for_each_pixel;
use crate::camera::Camera;

/// The longest side of the depth map, in pixels: enough to tell the nose
/// from the cheek behind it, small enough to cost a few milliseconds.
const MAX_SIDE: f64 = 1024.0;

/// The fade band's width as a share of the head's size in the photo (the
/// square root of its area there).
const FADE_SHARE: f64 = 0.05;

pub(crate) struct DepthMap {
    /// Map pixels per photo pixel.
    scale: f64,
    w: usize,
    h: usize,
    /// Per map pixel: the depth of the nearest surface of the pixel and its
    /// right and lower neighbours (so that a point on an occluding edge is
    /// not seen through it), and the fade.
    near: Vec<[f32; 2]>,
    /// How far behind the nearest surface a point still counts as seen.
    tolerance: f64,
    /// Photo pixels (x, y) of the background near the head.
    pub around: Vec<[f64; 2]>,
    /// Photo pixels (x, y) well inside the head.
    pub within: Vec<[f64; 2]>,
}

impl DepthMap {
    /// The head `vertices` with `triangles`, seen by `camera` in a photo of
    /// `size` pixels; `tolerance` in the vertices' units.
    pub fn new(
        camera: &Camera,
        vertices: &[Point3<f64>],
        triangles: &[[u32; 3]],
        size: [u32; 2],
        tolerance: f64,
    ) -> DepthMap {
        let scale = (MAX_SIDE / size[0].max(size[1]).max(1) as f64).min(1.0);
        let [w, h] = size.map(|s| ((s as f64 * scale).round() as usize).max(1));
        let cam: Vec<Point3<f64>> = vertices.iter().map(|p| camera.point_in_camera(p)).collect();
        let px = |p: &Point3<f64>| {
            [
                (camera.fx * p.x / p.z + camera.cx) * scale,
                (camera.fy * p.y / p.z + camera.cy) * scale,
            ]
        };
        let mut depth = vec![f32::INFINITY; w * h];
        for t in triangles {
            let [a, b, c] = t.map(|i| cam[i as usize]);
            if a.z <= 0.0 || b.z <= 0.0 || c.z <= 0.0 {
                continue;
            }
            let inv = [1.0 / a.z, 1.0 / b.z, 1.0 / c.z];
            for_each_pixel([px(&a), px(&b), px(&c)], [w, h], |x, y, l| {
                let z = (1.0 / (l[0] * inv[0] + l[1] * inv[1] + l[2] * inv[2])) as f32;
                let d = &mut depth[y * w + x];
                if z < *d {
                    *d = z;
                }
            });
        }
        let (fade, around, within) = match Window::around_cover(&depth, w, h) {
            Some(window) => window.fade_and_samples(&depth, [w, h], scale),
            None => (vec![0.0; w * h], Vec::new(), Vec::new()),
        };
        let mut near = Vec::with_capacity(w * h);
        for y in 0..h {
            for x in 0..w {
                let k = y * w + x;
                let mut nearest = depth[k];
                if x + 1 < w {
                    nearest = nearest.min(depth[k + 1]);
                }
                if y + 1 < h {
                    nearest = nearest.min(depth[k + w]);
                }
                near.push([nearest, fade[k]]);
            }
        }
        DepthMap {
            scale,
            w,
            h,
            near,
            tolerance,
            around,
            within,
        }
    }

    /// The map pixel (column, row) of photo pixel `(x, y)`, `None` outside
    /// the photo.
    fn pixel(&self, x: f64, y: f64) -> Option<(usize, usize)> {
        let (mx, my) = (x * self.scale, y * self.scale);
        if !(mx >= 0.0 && my >= 0.0) {
            return None;
        }
        let (mx, my) = (mx as usize, my as usize);
        (mx < self.w && my < self.h).then_some((mx, my))
    }

    /// The weight of a surface point at photo pixel `(x, y)` and depth `z`:
    /// zero where a nearer surface hides it or outside the photo, fading
    /// towards the silhouette and the border.
    pub fn weight(&self, x: f64, y: f64, z: f64) -> f32 {
        let Some((cx, cy)) = self.pixel(x, y) else {
            return 0.0;
        };
        let [nearest, fade] = self.near[cy * self.w + cx];
        if z > nearest as f64 + self.tolerance {
            return 0.0;
        }
        fade
    }
}

/// The part of a depth map that holds the head, with room around it for
/// the fade band and the background samples: nothing outside it is
/// covered or near enough to the head to matter.
struct Window {
    x0: usize,
    y0: usize,
    w: usize,
    h: usize,
}

impl Window {
    /// The window of the covered pixels of `depth` (`w` x `h`), `None`
    /// where none is.
    fn around_cover(depth: &[f32], w: usize, h: usize) -> Option<Window> {
        let (mut top, mut bottom, mut left, mut right) = (None, 0, w, 0);
        for (y, row) in depth.chunks_exact(w).take(h).enumerate() {
            if let Some(x) = row.iter().position(|d| d.is_finite()) {
                top.get_or_insert(y);
                bottom = y;
                left = left.min(x);
                right = right.max(row.iter().rposition(|d| d.is_finite()).unwrap_or(x));
            }
        }
        let top = top?;
        // The widest fade band the covered pixels can give, four times
        // over (the background samples' reach), and two pixels more.
        let area = ((right - left + 1) * (bottom - top + 1)) as f64;
        let margin = (4.0 * (FADE_SHARE * area.sqrt()).max(2.0)).ceil() as usize + 2;
        let (x0, y0) = (left.saturating_sub(margin), top.saturating_sub(margin));
        let (x1, y1) = ((right + margin).min(w - 1), (bottom + margin).min(h - 1));
        Some(Window {
            x0,
            y0,
            w: x1 - x0 + 1,
            h: y1 - y0 + 1,
        })
    }

    /// For the depth map `depth` of `w` x `h` pixels, `scale` map pixels per
    /// photo pixel: the fade of each map pixel, and the photo pixels just
    /// outside the head and well inside it.
    fn fade_and_samples(
        &self,
        depth: &[f32],
        [w, h]: [usize; 2],
        scale: f64,
    ) -> (Vec<f32>, Vec<[f64; 2]>, Vec<[f64; 2]>) {
        let (ww, wh) = (self.w, self.h);
        let mut window = Vec::with_capacity(ww * wh);
        for y in 0..wh {
            let k = (self.y0 + y) * w + self.x0;
            window.extend_from_slice(&depth[k..k + ww]);
        }
        let depth = window;
        // The head's outline: the eyes and the mouth are holes in the mesh,
        // not background; only what the photo's border reaches is.
        let covered = inside_outline(&depth, ww, wh);
        // The distances in from the outline and out from it.
        let (distance, outside) = rayon::join(
            || distance_to(&covered, false, ww, wh),
            || distance_to(&covered, true, ww, wh),
        );
        let area = covered.iter().filter(|&&c| c).count() as f64;
        let band = (FADE_SHARE * area.sqrt()).max(2.0) as f32;
        let mut fade = vec![0.0f32; w * h];
        for (y, row) in distance.chunks(ww).enumerate() {
            let k = (self.y0 + y) * w + self.x0;
            for (f, &d) in fade[k..k + ww].iter_mut().zip(row) {
                let t = (d / band).clamp(0.0, 1.0);
                *f = t * t * (3.0 - 2.0 * t);
            }
        }
        // The photo's pixels just outside the head, and well inside it.
        let at = |k: usize| {
            [
                ((self.x0 + k % ww) as f64 + 0.5) / scale,
                ((self.y0 + k / ww) as f64 + 0.5) / scale,
            ]
        };
        let around = (0..ww * wh)
            .filter(|&k| !covered[k] && outside[k] >= band && outside[k] <= 4.0 * band)
            .map(at)
            .collect();
        let within = (0..ww * wh)
            .filter(|&k| covered[k] && distance[k] >= 2.0 * band)
            .map(at)
            .collect();
        (fade, around, within)
    }
}

/// For each pixel, whether it lies inside the outline of the covered
/// pixels: covered, or in a hole that the uncovered pixels along the
/// image's border do not reach.
fn inside_outline(depth: &[f32], w: usize, h: usize) -> Vec<bool> {
    let mut inside = vec![true; w * h];
    // Each uncovered pixel is marked outside as it is reached, so none is
    // queued twice.
    let mut stack = Vec::new();
    let reach = |k: usize, inside: &mut [bool], stack: &mut Vec<usize>| {
        if inside[k] && !depth[k].is_finite() {
            inside[k] = false;
            stack.push(k);
        }
    };
    for x in 0..w {
        reach(x, &mut inside, &mut stack);
        reach((h - 1) * w + x, &mut inside, &mut stack);
    }
    for y in 0..h {
        reach(y * w, &mut inside, &mut stack);
        reach(y * w + w - 1, &mut inside, &mut stack);
    }
    while let Some(k) = stack.pop() {
        let (x, y) = (k % w, k / w);
        if x > 0 {
            reach(k - 1, &mut inside, &mut stack);
        }
        if x + 1 < w {
            reach(k + 1, &mut inside, &mut stack);
        }
        if y > 0 {
            reach(k - w, &mut inside, &mut stack);
        }
        if y + 1 < h {
            reach(k + w, &mut inside, &mut stack);
        }
    }
    inside
}

/// For each pixel, its distance (chamfer, in pixels) to the nearest pixel
/// whose `covered` flag is `to`; past the image's edge counts as
/// uncovered.
fn distance_to(covered: &[bool], to: bool, w: usize, h: usize) -> Vec<f32> {
    const STRAIGHT: f32 = 1.0;
    const DIAGONAL: f32 = std::f32::consts::SQRT_2;
    // One pixel of padding all round holds what lies past the edge.
    let edge = if to { f32::INFINITY } else { 0.0 };
    let pw = w + 2;
    let mut d = vec![edge; pw * (h + 2)];
    for (row, covered) in d[pw..].chunks_mut(pw).zip(covered.chunks(w)) {
        for (d, &c) in row[1..=w].iter_mut().zip(covered) {
            *d = if c == to { 0.0 } else { f32::INFINITY };
        }
    }
    // Each pass takes the row before it into a whole row at once, then
    // runs along the row (the minima are exact, so their order is free).
    let from_row = |row: &mut [f32], before: &[f32]| {
        for (i, d) in row.iter_mut().enumerate().take(w + 1).skip(1) {
            *d = d
                .min(before[i] + STRAIGHT)
                .min(before[i - 1] + DIAGONAL)
                .min(before[i + 1] + DIAGONAL);
        }
    };
    for y in 1..=h {
        let (above, rest) = d.split_at_mut(y * pw);
        let row = &mut rest[..pw];
        from_row(row, &above[(y - 1) * pw..]);
        for i in 1..=w {
            row[i] = row[i].min(row[i - 1] + STRAIGHT);
        }
    }
    for y in (1..=h).rev() {
        let (upto, below) = d.split_at_mut((y + 1) * pw);
        let row = &mut upto[y * pw..];
        from_row(row, &below[..pw]);
        for i in (1..=w).rev() {
            row[i] = row[i].min(row[i + 1] + STRAIGHT);
        }
    }
    let mut out = Vec::with_capacity(w * h);
    for row in d[pw..pw * (h + 1)].chunks(pw) {
        out.extend_from_slice(&row[1..=w]);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_hole_in_the_head_is_inside_its_outline() {
        // A covered ring round a hole, and a bay open to the border.
        let (w, h) = (12, 10);
        let depth: Vec<f32> = (0..w * h)
            .map(|k| {
                let (x, y) = (k % w, k / w);
                let ring = (2..=8).contains(&x) && (2..=7).contains(&y);
                let hole = (4..=6).contains(&x) && (4..=5).contains(&y);
                let bay = x <= 3 && y == 3;
                if ring && !hole && !bay {
                    1.0
                } else {
                    f32::INFINITY
                }
            })
            .collect();
        let inside = inside_outline(&depth, w, h);
        assert!(inside[4 * w + 5], "the hole");
        assert!(inside[2 * w + 2], "the ring");
        assert!(!inside[3 * w + 3], "the bay reaches the border");
        assert!(!inside[0] && !inside[9 * w + 11], "the border");
        assert_eq!(inside.iter().filter(|&&i| i).count(), 7 * 6 - 2);
    }

    #[test]
    fn distance_grows_inwards_from_the_edge() {
        // A 9 x 9 square covered but for its border ring.
        let (w, h) = (9, 9);
        let covered: Vec<bool> = (0..w * h)
            .map(|k| {
                let (x, y) = (k % w, k / w);
                !(x == 0 || y == 0 || x == w - 1 || y == h - 1)
            })
            .collect();
        let d = distance_to(&covered, false, w, h);
        let out = distance_to(&covered, true, w, h);
        assert_eq!(out[1], 1.0);
        assert_eq!(out[w + 1], 0.0);
        assert_eq!(d[0], 0.0);
        assert_eq!(d[w + 1], 1.0);
        assert_eq!(d[4 * w + 4], 4.0);
    }
}
