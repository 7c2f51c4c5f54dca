//! Which colours of a photo are the background's: a colour histogram of
//! the photo just outside the head's outline against one of the head well
//! inside it, so that a texel whose colour only the background has is not
//! taken from that photo, however far the fitted outline is off.
use image::RgbaImage;

/// Levels per channel of the histograms.
const LEVELS: usize = 16;

pub(crate) struct Background {
    /// Per colour bin, the weight a photo's colour there keeps (0: only the
    /// background has it).
    keep: Vec<f32>,
}

impl Background {
    /// From `photo`'s pixels `around` the head and `within` it.
    pub fn new(photo: &RgbaImage, around: &[[f64; 2]], within: &[[f64; 2]]) -> Background {
        let histogram = |at: &[[f64; 2]]| {
            let mut h = vec![0.0f64; LEVELS * LEVELS * LEVELS];
            for &[x, y] in at {
                if let Some(p) = photo.get_pixel_checked(x as u32, y as u32) {
                    h[bin(p.0)] += 1.0;
                }
            }
            let total = at.len().max(1) as f64;
            for v in &mut h {
                *v /= total;
            }
            h
        };
        let (bg, head) = (histogram(around), histogram(within));
        // A colour the head shows at least a third as often as the
        // background keeps its weight; one only the background shows, none.
        let floor = 0.5 / (LEVELS * LEVELS * LEVELS) as f64;
        let keep = bg
            .iter()
            .zip(&head)
            .map(|(&b, &f)| {
                let skin = (f + floor * 1e-3) / (f + b + floor * 2e-3);
                ((skin - 0.1) / 0.15).clamp(0.0, 1.0) as f32
            })
            .collect();
        Background { keep }
    }

    /// The weight a photo colour `rgba` keeps.
    pub fn keep(&self, rgba: [u8; 4]) -> f32 {
        self.keep[bin(rgba)]
    }
}

fn bin(p: [u8; 4]) -> usize {
    let q = |c: u8| c as usize * LEVELS / 256;
    (q(p[0]) * LEVELS + q(p[1])) * LEVELS + q(p[2])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_colour_only_the_background_has_is_dropped() {
        let mut photo = RgbaImage::from_pixel(20, 10, image::Rgba([0, 250, 0, 255]));
        for y in 0..10 {
            for x in 10..20 {
                photo.put_pixel(x, y, image::Rgba([200, 150, 120, 255]));
            }
        }
        let around: Vec<[f64; 2]> = (0..10).map(|y| [2.5, y as f64 + 0.5]).collect();
        let within: Vec<[f64; 2]> = (0..10).map(|y| [15.5, y as f64 + 0.5]).collect();
        let b = Background::new(&photo, &around, &within);
        assert_eq!(b.keep([0, 250, 0, 255]), 0.0);
        assert_eq!(b.keep([200, 150, 120, 255]), 1.0);
        assert_eq!(
            b.keep([90, 30, 200, 255]),
            1.0,
            "a colour neither has is kept"
        );
    }
}
