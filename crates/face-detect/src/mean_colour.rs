//! The mean colour about each pixel of an image region, from integral
//! images: what judges a pixel by its neighbourhood rather than its own
//! grain.
use image::RgbImage;

/// The mean colour of the pixels within `half` of each pixel of a region
/// of an image (those of the region), from integral images.
pub(crate) struct MeanColour {
    from: [usize; 2],
    size: [usize; 2],
    half: usize,
    sums: Vec<[f64; 3]>,
}

impl MeanColour {
    /// Over the region from pixel `from` to pixel `to`, both included.
    pub(crate) fn new(img: &RgbImage, from: [usize; 2], to: [usize; 2], half: usize) -> MeanColour {
        let size = [to[0] + 1 - from[0], to[1] + 1 - from[1]];
        let stride = size[0] + 1;
        let mut sums = vec![[0.0; 3]; stride * (size[1] + 1)];
        for y in 0..size[1] {
            let mut row = [0.0; 3];
            for x in 0..size[0] {
                let p = img.get_pixel((from[0] + x) as u32, (from[1] + y) as u32).0;
                let above = sums[y * stride + x + 1];
                for k in 0..3 {
                    row[k] += f64::from(p[k]);
                }
                sums[(y + 1) * stride + x + 1] =
                    [row[0] + above[0], row[1] + above[1], row[2] + above[2]];
            }
        }
        MeanColour {
            from,
            size,
            half,
            sums,
        }
    }

    /// The mean colour about pixel (`x`, `y`) of the region.
    pub(crate) fn at(&self, x: usize, y: usize) -> [f64; 3] {
        let (x, y) = (x - self.from[0], y - self.from[1]);
        let (a0, b0) = (x.saturating_sub(self.half), y.saturating_sub(self.half));
        let (a1, b1) = (
            (x + self.half + 1).min(self.size[0]),
            (y + self.half + 1).min(self.size[1]),
        );
        let stride = self.size[0] + 1;
        let s = |a: usize, b: usize| self.sums[b * stride + a];
        let n = ((a1 - a0) * (b1 - b0)) as f64;
        let [p, q, r, t] = [s(a1, b1), s(a0, b1), s(a1, b0), s(a0, b0)];
        std::array::from_fn(|k| (p[k] - q[k] - r[k] + t[k]) / n)
    }
}
