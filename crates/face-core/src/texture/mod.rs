//! The person's skin on the head: one texture for the head's UV layout,
//! taken from the photos.
//!
//! For each texel: its point on the adapted surface and, in each photo,
//! whether that point is seen (a depth buffer of the head from the photo's
//! camera, so the nose hides the cheek behind it) and with what weight: the
//! viewing angle (fading out towards grazing angles), the photo's pixel
//! density there, and the distance to the head's silhouette and to the
//! photo's border (so that a small error of the fitted shape never takes
//! the background in). Then:
//! - the other photo's colours are matched to the first's by a gain per
//!   channel: the ratio of the two photos' smooth colours where both see the
//!   skin, carried smoothly over the rest (so light falling differently on
//!   the two photos leaves no seam), or one global gain where they share
//!   too little;
//! - the photos are blended in two bands: the low frequencies by the
//!   weights, so no seam shows, and the detail from the best photo alone,
//!   so no detail is doubled where the photos disagree by a little;
//! - what no photo sees is taken from its mirror image across the face's
//!   symmetry plane, where a photo sees that;
//! - what is left, and the gutters between UV islands (so that mipmaps do
//!   not bleed), is filled smoothly from around it (push-pull).
//!
//! Colours are blended in linear light and written as sRGB.
mod atlas;
mod background;
mod depth;
mod fill;

use image::{RgbImage, RgbaImage};
use nalgebra::{Point3, Vector3};
use rayon::prelude::*;

use crate::adapt::Adaptation;
use crate::camera::Camera;
use crate::io::export::vertex_normals;
use crate::model::{MeshUvs, Model};
use crate::symmetry::Plane;

/// A photo and the camera that took it (the adaptation's, rig frame).
#[derive(Clone, Copy, Debug)]
pub struct Photo<'a> {
    /// The camera, in the frame of the head's vertices.
    pub camera: Camera,
    /// The photo, upright, in the camera's pixels.
    pub image: &'a RgbaImage,
}

/// The smallest and largest texture side (`face-cli adapt` peaks at 340 MB
/// at 2048 and 910 MB at 4096, already more texels than a phone photo has
/// of the face).
pub const SIZES: std::ops::RangeInclusive<u32> = 16..=4096;

/// What a texture is made from: one photo per layer, direct or mirrored.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Source {
    /// A texel no triangle covers (a gutter between UV islands, padded).
    Unused,
    /// Mostly from this photo (its index in the photos given).
    Photo(u8),
    /// From this photo's view of the mirror image of the point.
    Mirrored(u8),
    /// Seen by no photo, directly or mirrored: filled from around it.
    Filled,
}

/// The share of the head's texels (those a triangle covers) by source.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct Shares {
    /// Mostly from each photo, in the order given.
    pub photos: Vec<f64>,
    /// From a mirror image.
    pub mirrored: f64,
    /// Filled from around.
    pub filled: f64,
}

/// A texture for the head.
#[derive(Clone, Debug)]
pub struct Texture {
    /// The texture (sRGB), row 0 at the top.
    pub image: RgbImage,
    /// The UVs the texture is laid out for (OBJ convention, v up): the
    /// model's, with its unit tiles packed side by side into one image.
    pub uvs: MeshUvs,
    /// Where each texel came from, row-major.
    pub source: Vec<Source>,
    /// The shares of the head's texels by source.
    pub shares: Shares,
    /// Each photo's global gain against the first's (linear light; the
    /// first's is 1): its summed colours against the first's where both
    /// see the skin. The gain applied varies smoothly about it. 1 where
    /// the photos' ratios vary too much over that skin to be exposure
    /// (light that moves with each camera): they are then applied only
    /// near the skin both see.
    pub gains: Vec<[f64; 3]>,
}

/// Why no texture was made.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum TextureError {
    /// The mesh has no UVs to lay a texture out on.
    #[error("the model's mesh has no texture coordinates (UVs): no texture can be laid out")]
    NoUvs,
    /// A texture side outside [`SIZES`].
    #[error("a texture of {0} x {0} texels; the side must be 16 to 4096")]
    Size(u32),
    /// The vertices are not the mesh's.
    #[error("{given} vertices for a mesh of {mesh}")]
    Vertices {
        /// Vertices given.
        given: usize,
        /// The mesh's.
        mesh: usize,
    },
    /// No photo, or more than two.
    #[error("{0} photos: a texture is made from one or two")]
    Photos(usize),
}

/// The angle past which a photo gives nothing (80 degrees from straight
/// on), as a cosine.
const GRAZING_COS: f64 = 0.17;

/// Below this much direct weight a texel also takes its mirror image.
const MIRROR_BELOW: f32 = 0.15;

/// Texels per cell of the grid the low band is blurred on.
const CELL: usize = 8;

/// Texels per side of the first coarse level of the fill (push-pull) of
/// what no photo gave: the 4 x 4 texels that a mipmap two levels down
/// averages anyway.
const FILL_BLOCK: usize = 4;

/// Layers: each photo direct, then each photo mirrored.
const MAX_LAYERS: usize = 4;

/// The texture of the head whose rig-frame `vertices` has the `triangles`
/// and `uvs` of its model, from `photos`; `mirror` is the face's symmetry
/// plane (rig frame), where known; `size` the texture's side.
pub fn texture(
    triangles: &[[u32; 3]],
    uvs: Option<&MeshUvs>,
    vertices: &[Point3<f64>],
    mirror: Option<&Plane>,
    photos: &[Photo],
    size: u32,
) -> Result<Texture, TextureError> {
    let uvs = uvs.ok_or(TextureError::NoUvs)?;
    if !SIZES.contains(&size) {
        return Err(TextureError::Size(size));
    }
    if !(1..=2).contains(&photos.len()) {
        return Err(TextureError::Photos(photos.len()));
    }
    let used = triangles
        .iter()
        .flatten()
        .map(|&i| i as usize + 1)
        .max()
        .unwrap_or(0);
    if used > vertices.len() || uvs.triangles.len() != triangles.len() {
        return Err(TextureError::Vertices {
            given: vertices.len(),
            mesh: used,
        });
    }
    let atlas = atlas::Atlas::new(uvs, size, CELL);
    let sampler = Sampler::new(triangles, vertices, photos, mirror, &atlas);
    let n = size as usize;
    let layers = 2 * photos.len();
    let cells = n.div_ceil(CELL);

    // Pass 1, by bands of CELL rows: each texel's layers, the low band's
    // sums per cell, and the sums that match the photos' colours.
    let bands: Vec<Band> = (0..cells)
        .into_par_iter()
        .map(|band| {
            let mut out = Band::new(n, cells, layers);
            let covers = atlas.band(band);
            let mut others = covers.other.iter().peekable();
            let (mut row, mut scratch) = (Vec::new(), Scratch::default());
            for y in band * CELL..((band + 1) * CELL).min(n) {
                let first = (y - band * CELL) * n;
                let triangles = &covers.triangle[first..first + n];
                sampler.row(triangles, y, &mut row, &mut scratch);
                let mut row = row.iter();
                for (x, &t) in triangles.iter().enumerate() {
                    let k = first + x;
                    if t == atlas::NONE {
                        out.texels.push(Stored::empty(false));
                        continue;
                    }
                    // The texel's point on each triangle its UVs give it;
                    // the one the photos see best (the other on a tie).
                    // (`row` holds one texel per covered one.)
                    let mut texel = row.next().unwrap_or(&Texel::EMPTY);
                    let second;
                    if let Some(&(_, other)) = others.next_if(|&&(o, _)| o as usize == k) {
                        let centre = [x as f32 + 0.5, y as f32 + 0.5];
                        second = sampler.texel(other as usize, centre);
                        if second.top() >= texel.top() {
                            texel = &second;
                        }
                    }
                    out.add_overlap(texel, photos.len());
                    if let Some(best) = texel.best {
                        for (j, &w) in texel.weights[..layers].iter().enumerate() {
                            if w > 0.0 {
                                let cell = &mut out.cells[(x / CELL) * layers + j];
                                let c = &texel.colours[j];
                                *cell = [
                                    cell[0] + w,
                                    cell[1] + w * c[0],
                                    cell[2] + w * c[1],
                                    cell[3] + w * c[2],
                                ];
                            }
                        }
                        out.texels.push(Stored::of(texel, best));
                    } else {
                        out.texels.push(Stored::empty(true));
                    }
                }
            }
            out.count_levels(photos.len());
            out
        })
        .collect();
    let mut gains = gains(&bands, photos.len());
    // The low band of each layer: its weighted colours blurred on the grid
    // of cells, divided by its blurred weights.
    let radius = (n / 1024).max(1);
    let mut low = vec![vec![[0.0f32; 3]; cells * cells]; layers];
    let mut low_weight = vec![vec![0.0f32; cells * cells]; layers];
    low.par_iter_mut()
        .zip(&mut low_weight)
        .enumerate()
        .for_each(|(j, (low, low_weight))| {
            let mut channels = vec![vec![0.0f32; cells * cells]; 4];
            for (row, band) in bands.iter().enumerate() {
                for x in 0..cells {
                    let s = band.cells[x * layers + j];
                    for c in 0..4 {
                        channels[c][row * cells + x] = s[c];
                    }
                }
            }
            for ch in &mut channels {
                fill::blur(ch, cells, cells, radius);
            }
            for (i, l) in low.iter_mut().enumerate() {
                let w = channels[0][i];
                if w > 1e-6 {
                    *l = [channels[1][i] / w, channels[2][i] / w, channels[3][i] / w];
                }
            }
            *low_weight = std::mem::take(&mut channels[0]);
        });
    let clipped = clipped_share(&bands, &gains);
    let (gain_grid, shading) = gain_fields(&low, &low_weight, &gains, clipped, cells);
    if shading {
        // No exposure could be told from the shading: none is applied
        // beyond the skin both photos see.
        gains[1] = [1.0; 3];
    }

    // Pass 2, by FILL_BLOCK rows: the blended low band plus the best
    // layer's detail, as sRGB bytes, and the first coarse level of the fill
    // of what no photo gave.
    let to_srgb = srgb_table();
    // (At most 4095 after rounding: the mask only spares a bounds check.)
    let byte = |v: f32| to_srgb[(v.clamp(0.0, 1.0) * 4095.0 + 0.5) as u32 as usize & 4095];
    let srgb = |c: [f32; 3]| [byte(c[0]), byte(c[1]), byte(c[2])];
    let side = n.div_ceil(FILL_BLOCK);
    let mut bytes = vec![0u8; 3 * n * n];
    let mut source = vec![Source::Unused; n * n];
    let mut coarse = vec![[0.0f32; 3]; side * side];
    let mut coarse_weight = vec![0.0f32; side * side];
    // Each layer's photo (a table: a division per texel and layer costs).
    let photo_of: [usize; MAX_LAYERS] = std::array::from_fn(|j| j % photos.len());
    // Where each texel column falls on the grid of cells.
    let columns = fill::Along::columns(n, cells, CELL);
    bytes
        .par_chunks_mut(3 * FILL_BLOCK * n)
        .zip(source.par_chunks_mut(FILL_BLOCK * n))
        .zip(coarse.par_chunks_mut(side))
        .zip(coarse_weight.par_chunks_mut(side))
        .enumerate()
        .for_each(|(block, (((bytes, source), coarse), coarse_weight))| {
            for (r, (bytes, source)) in bytes
                .chunks_mut(3 * n)
                .zip(source.chunks_mut(n))
                .enumerate()
            {
                let y = FILL_BLOCK * block + r;
                // The low bands and gains along the texel row, on the grid
                // of cells (interpolated down the grid once per row).
                let cy = (y as f32 + 0.5) / CELL as f32;
                let row = |g: &Vec<[f32; 3]>| fill::row_at(g, cells, cells, cy);
                let low_rows: Vec<_> = low.iter().map(row).collect();
                let gain_rows: Vec<_> = gain_grid.iter().map(row).collect();
                let texels = &bands[y / CELL].texels[(y % CELL) * n..][..n];
                for (x, s) in texels.iter().enumerate() {
                    let Some(best) = s.best() else {
                        if s.covered {
                            source[x] = Source::Filled;
                        }
                        continue;
                    };
                    let at = columns[x];
                    let alone = s
                        .weights
                        .iter()
                        .enumerate()
                        .all(|(j, &w)| w == 0 || j == best);
                    let colour = if alone {
                        // One layer alone: its low band and its detail are
                        // its own colour again.
                        let g = at.of(&gain_rows[photo_of[best]]);
                        let channel = |c: usize| g[c] * (s.colour[c] as f32 / 65535.0);
                        [channel(0), channel(1), channel(2)]
                    } else {
                        let mut sum = [0.0f32; 3];
                        let mut total = 0.0f32;
                        let (mut best_low, mut g) = ([0.0f32; 3], [0.0f32; 3]);
                        for j in 0..layers {
                            let w = s.weights[j] as f32;
                            if w == 0.0 && j != best {
                                continue;
                            }
                            let l = at.of(&low_rows[j]);
                            let gj = at.of(&gain_rows[photo_of[j]]);
                            if j == best {
                                (best_low, g) = (l, gj);
                            }
                            for c in 0..3 {
                                sum[c] += w * gj[c] * l[c];
                            }
                            total += w;
                        }
                        let channel = |c: usize| {
                            let detail = s.colour[c] as f32 / 65535.0 - best_low[c];
                            (sum[c] / total.max(1e-6) + g[c] * detail).max(0.0)
                        };
                        [channel(0), channel(1), channel(2)]
                    };
                    bytes[3 * x..3 * x + 3].copy_from_slice(&srgb(colour));
                    let cell = &mut coarse[x / FILL_BLOCK];
                    for c in 0..3 {
                        cell[c] += colour[c];
                    }
                    coarse_weight[x / FILL_BLOCK] += 1.0;
                    source[x] = if best < photos.len() {
                        Source::Photo(best as u8)
                    } else {
                        Source::Mirrored((best - photos.len()) as u8)
                    };
                }
            }
            fill::normalise(coarse, coarse_weight);
        });
    // What no photo gave, filled smoothly from around it (push-pull), and
    // the gutters between UV islands with it.
    fill::fill_level(&mut coarse, &coarse_weight, side, side);
    // Where each texel column falls on the grid of fill blocks.
    let blocks = fill::Along::columns(n, side, FILL_BLOCK);
    bytes
        .par_chunks_mut(3 * n)
        .zip(source.par_chunks(n))
        .enumerate()
        .for_each(|(y, (bytes, source))| {
            let gave = |s: &Source| matches!(s, Source::Photo(_) | Source::Mirrored(_));
            if source.iter().all(gave) {
                return;
            }
            let row = fill::row_at(&coarse, side, side, (y as f32 + 0.5) / FILL_BLOCK as f32);
            for (x, s) in source.iter().enumerate() {
                if !gave(s) {
                    let c = blocks[x].of(&row);
                    bytes[3 * x..3 * x + 3].copy_from_slice(&srgb(c));
                }
            }
        });
    let image = RgbImage::from_raw(size, size, bytes).unwrap_or_default();
    let shares = shares(&source, photos.len());
    Ok(Texture {
        image,
        uvs: atlas.uvs,
        source,
        shares,
        gains,
    })
}

/// The face's plane of symmetry on the adapted head: the model's own,
/// carried by the adaptation's pose into the rig frame.
pub fn mirror_plane(model: &Model, adaptation: &Adaptation) -> Option<Plane> {
    let pose = adaptation.pose();
    model
        .symmetry_plane
        .map(|p| p.transformed(&pose.rotation(), pose.scale, &pose.translation))
}

/// The UVs a texture of `uvs` is laid out for: its unit tiles (UDIMs)
/// packed side by side into one image (the shipped head's two tiles each
/// take half the width).
pub fn packed_uvs(uvs: &MeshUvs) -> MeshUvs {
    atlas::pack(uvs)
}

/// How a texture is stored.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ImageFormat {
    /// Lossless PNG.
    #[default]
    Png,
    /// JPEG at quality 92: a fifth of the size.
    Jpeg,
}

impl ImageFormat {
    /// The file extension.
    pub fn extension(self) -> &'static str {
        match self {
            ImageFormat::Png => "png",
            ImageFormat::Jpeg => "jpg",
        }
    }

    /// The MIME type glTF names it by.
    pub fn mime(self) -> &'static str {
        match self {
            ImageFormat::Png => "image/png",
            ImageFormat::Jpeg => "image/jpeg",
        }
    }
}

/// A texture ready to write: its UVs and its encoded image.
#[derive(Clone, Debug, PartialEq)]
pub struct Encoded {
    /// The UVs the image is laid out for ([`Texture::uvs`]).
    pub uvs: MeshUvs,
    /// The image file's bytes.
    pub bytes: Vec<u8>,
    /// Their format.
    pub format: ImageFormat,
}

/// `image` as `format` bytes.
pub fn encode(image: &RgbImage, format: ImageFormat) -> Vec<u8> {
    use image::ImageEncoder;
    let mut bytes = Vec::new();
    let (w, h) = image.dimensions();
    let written = match format {
        ImageFormat::Png => image::codecs::png::PngEncoder::new_with_quality(
            &mut bytes,
            image::codecs::png::CompressionType::Fast,
            image::codecs::png::FilterType::Adaptive,
        )
        .write_image(image.as_raw(), w, h, image::ExtendedColorType::Rgb8),
        ImageFormat::Jpeg => image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, 92)
            .write_image(image.as_raw(), w, h, image::ExtendedColorType::Rgb8),
    };
    // Encoding into memory fails only on a wrong buffer size, which an
    // `RgbImage` cannot have.
    debug_assert!(written.is_ok(), "{written:?}");
    bytes
}

impl Texture {
    /// The texture encoded as `format`, with its UVs.
    pub fn encoded(&self, format: ImageFormat) -> Encoded {
        Encoded {
            uvs: self.uvs.clone(),
            bytes: encode(&self.image, format),
            format,
        }
    }

    /// Where each texel came from, as a picture: the first photo red, the
    /// second green (darker where mirrored), filled blue, unused black.
    pub fn source_image(&self) -> RgbImage {
        let side = self.image.width();
        RgbImage::from_fn(side, side, |x, y| {
            image::Rgb(match self.source[(y * side + x) as usize] {
                Source::Unused => [0, 0, 0],
                Source::Photo(0) => [230, 70, 60],
                Source::Photo(_) => [70, 200, 80],
                Source::Mirrored(0) => [120, 35, 30],
                Source::Mirrored(_) => [35, 100, 40],
                Source::Filled => [60, 80, 230],
            })
        })
    }
}

/// The gain per channel that matches each photo's linear colours to the
/// first's, over the skin both see well; 1 where they share too little.
fn gains(bands: &[Band], photos: usize) -> Vec<[f64; 3]> {
    let mut sums = [[0.0f64; 3]; 2];
    let mut count = 0.0;
    for b in bands {
        for (s, bs) in sums.iter_mut().zip(&b.overlap) {
            for c in 0..3 {
                s[c] += bs[c];
            }
        }
        count += b.overlap_weight;
    }
    let mut gains = vec![[1.0; 3]; photos];
    // At least a few hundred texels of shared skin.
    if photos == 2 && count > 200.0 {
        gains[1] = std::array::from_fn(|c| {
            let g = sums[0][c] / sums[1][c];
            if g.is_finite() {
                g.clamp(0.25, 4.0)
            } else {
                1.0
            }
        });
    }
    gains
}

/// Per photo, a smooth gain per channel on the grid of cells: the first
/// photo's 1; the second's the ratio of the two photos' low bands where
/// both see the skin well (so that light falling differently on the two
/// photos leaves no seam), carried smoothly from there over the rest, and
/// the global `gains` where they share no cell.
/// `clipped`: the share of the second photo's skin that its global gain
/// lifts past white.
fn gain_fields(
    low: &[Vec<[f32; 3]>],
    weight: &[Vec<f32>],
    gains: &[[f64; 3]],
    clipped: f64,
    cells: usize,
) -> (Vec<Vec<[f32; 3]>>, bool) {
    let mut fields = vec![vec![[1.0f32; 3]; cells * cells]];
    if gains.len() < 2 {
        return (fields, false);
    }
    let global = gains[1].map(|g| g as f32);
    let top = weight[0]
        .iter()
        .chain(&weight[1])
        .fold(0.0f32, |a, &b| a.max(b));
    let mut field = vec![global; cells * cells];
    let mut known = vec![false; cells * cells];
    for i in 0..cells * cells {
        if weight[0][i] > 0.1 * top && weight[1][i] > 0.1 * top {
            for c in 0..3 {
                let r = low[0][i][c] / low[1][i][c];
                field[i][c] = if r.is_finite() {
                    r.clamp(0.25, 4.0)
                } else {
                    global[c]
                };
            }
            known[i] = true;
        }
    }
    // Exposure and white balance scale a photo alike everywhere; light that
    // moves with the camera (a flash, a lamp beside it) shades the skin
    // both see differently from place to place. Where the ratios vary
    // that much, they are shading: they hold near the skin both see (to
    // hide the seam) and fade out away from it, instead of being carried
    // over skin that only one photo sees and lights well.
    // Measured: 0.02 to 0.04 on photos that differ only in exposure and
    // white balance, 0.37 on the examples' photos, each lit from beside
    // its camera.
    // Nor is a gain that would lift the photo's own skin past white its
    // exposure: a photo exposed that much darker holds no skin so bright.
    // (Light from beside each camera can shade the skin both see alike
    // throughout: about 1.5 times darker in one photo with a spread of
    // 0.14 on the truth test's lit photos, where that gain lifted 4.5 % of
    // the profile's skin past white.)
    let shading = ratio_spread(&field, &known) > SHADING_SPREAD || clipped > CLIPPED_SHARE;
    if shading {
        fields.push(local_field(field, &known, cells));
        return (fields, true);
    }
    if known.iter().any(|&k| k) {
        fill::push_pull(&mut field, &known, cells, cells);
        for c in 0..3 {
            let mut channel: Vec<f32> = field.iter().map(|f| f[c]).collect();
            fill::blur(&mut channel, cells, cells, 4);
            // The blur counts past the edge as zero: divide by its weight.
            let mut ones = vec![1.0f32; cells * cells];
            fill::blur(&mut ones, cells, cells, 4);
            for ((f, v), o) in field.iter_mut().zip(&channel).zip(&ones) {
                f[c] = v / o.max(1e-6);
            }
        }
    }
    fields.push(field);
    (fields, false)
}

/// Above this spread of the log ratios over the shared cells, the ratios
/// are taken for shading, not exposure (see [`gain_fields`]).
const SHADING_SPREAD: f64 = 0.15;

/// Above this share of a photo's skin lifted past white, its gain is taken
/// for shading, not exposure (see [`gain_fields`]).
const CLIPPED_SHARE: f64 = 1e-3;

/// The share of the second photo's skin (the texels it gave) that its
/// global `gains` lift past white in any channel (0 with one photo).
fn clipped_share(bands: &[Band], gains: &[[f64; 3]]) -> f64 {
    let Some(g) = gains.get(1) else {
        return 0.0;
    };
    let total: u32 = bands
        .iter()
        .map(|b| b.levels[1][0].iter().sum::<u32>())
        .sum();
    (0..3)
        .map(|c| {
            // Level l holds the linear values from l / LEVELS.
            let first = ((LEVELS as f64 / g[c]).ceil() as usize).min(LEVELS);
            let over: u32 = bands
                .iter()
                .map(|b| b.levels[1][c][first..].iter().sum::<u32>())
                .sum();
            over as f64 / total.max(1) as f64
        })
        .fold(0.0, f64::max)
}

/// Levels of the histograms of each photo's skin, per channel.
const LEVELS: usize = 256;

/// The standard deviation of the log of the luminance-like mean ratio over
/// the known cells (0 where fewer than two).
fn ratio_spread(field: &[[f32; 3]], known: &[bool]) -> f64 {
    let logs: Vec<f64> = field
        .iter()
        .zip(known)
        .filter(|(_, k)| **k)
        .map(|(f, _)| (f.iter().map(|&g| g as f64).sum::<f64>() / 3.0).ln())
        .collect();
    if logs.len() < 2 {
        return 0.0;
    }
    let mean = logs.iter().sum::<f64>() / logs.len() as f64;
    (logs.iter().map(|l| (l - mean).powi(2)).sum::<f64>() / logs.len() as f64).sqrt()
}

/// The gain field where the ratios are shading: the known cells' ratios,
/// filled around them by push-pull, and faded to 1 over about 8 cells away
/// from them.
fn local_field(mut field: Vec<[f32; 3]>, known: &[bool], cells: usize) -> Vec<[f32; 3]> {
    fill::push_pull(&mut field, known, cells, cells);
    let mut near: Vec<f32> = known.iter().map(|&k| if k { 1.0 } else { 0.0 }).collect();
    fill::blur(&mut near, cells, cells, 8);
    for (f, n) in field.iter_mut().zip(&near) {
        let keep = (2.0 * n).min(1.0);
        for g in f.iter_mut() {
            *g = 1.0 + (*g - 1.0) * keep;
        }
    }
    field
}

fn shares(source: &[Source], photos: usize) -> Shares {
    // Per photo, then mirrored, filled and covered: counted by rows of
    // texels in parallel.
    let count = |source: &[Source]| {
        let mut counts = vec![0usize; photos + 3];
        for s in source {
            match *s {
                Source::Unused => continue,
                Source::Photo(k) => counts[k as usize] += 1,
                Source::Mirrored(_) => counts[photos] += 1,
                Source::Filled => counts[photos + 1] += 1,
            }
            counts[photos + 2] += 1;
        }
        counts
    };
    let add = |a: Vec<usize>, b: Vec<usize>| a.iter().zip(&b).map(|(a, b)| a + b).collect();
    let mut counts = source
        .par_chunks(1 << 16)
        .map(count)
        .reduce(|| vec![0; photos + 3], add);
    let (covered, filled, mirrored) = (
        counts.pop().unwrap_or(0),
        counts.pop().unwrap_or(0),
        counts.pop().unwrap_or(0),
    );
    let share = |c: usize| c as f64 / covered.max(1) as f64;
    Shares {
        photos: counts.into_iter().map(share).collect(),
        mirrored: share(mirrored),
        filled: share(filled),
    }
}

/// The linear light of an sRGB value, both 0..1.
pub fn linear_of_srgb(s: f64) -> f64 {
    if s <= 0.040_45 {
        s / 12.92
    } else {
        ((s + 0.055) / 1.055).powf(2.4)
    }
}

/// The sRGB value of linear light, both 0..1.
pub fn srgb_of_linear(v: f64) -> f64 {
    if v <= 0.003_130_8 {
        12.92 * v
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    }
}

/// sRGB bytes of linear values `i / 4095`.
fn srgb_table() -> [u8; 4096] {
    std::array::from_fn(|i| {
        (srgb_of_linear(i as f64 / 4095.0) * 255.0)
            .round()
            .clamp(0.0, 255.0) as u8
    })
}

/// Linear values of sRGB bytes.
fn linear_table() -> [f32; 256] {
    std::array::from_fn(|i| linear_of_srgb(i as f64 / 255.0) as f32)
}

/// One texel's layers, as pass 1 finds them.
#[derive(Clone)]
struct Texel {
    weights: [f32; MAX_LAYERS],
    colours: [[f32; 3]; MAX_LAYERS],
    best: Option<usize>,
}

impl Texel {
    const EMPTY: Texel = Texel {
        weights: [0.0; MAX_LAYERS],
        colours: [[0.0; 3]; MAX_LAYERS],
        best: None,
    };

    /// The best layer's weight.
    fn top(&self) -> f32 {
        self.best.map_or(0.0, |b| self.weights[b])
    }

    /// Sets the best of the first `layers` layers, if any has weight.
    fn choose_best(&mut self, layers: usize) {
        let (best, &top) = self.weights[..layers]
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .unwrap_or((0, &0.0));
        self.best = (top > 1e-4).then_some(best);
    }
}

/// Pass 1's working space for one row of texels (kept between rows).
#[derive(Default)]
struct Scratch {
    /// Per covered texel of the row: its triangle and its offset from the
    /// triangle's origin.
    covered: Vec<(usize, [f32; 2])>,
    /// The covered texels a layer is sampled at (their index in `covered`),
    /// and the share of weight the layer may give each.
    at: Vec<(u32, f32)>,
    /// Per texel the layer gives weight: its index in `covered`, and its
    /// photo x, y, depth and weight times share.
    views: Vec<(u32, [f32; 4])>,
    /// Per entry of `views`: the depth map's weight there.
    seen: Vec<f32>,
}

/// A texel as kept for pass 2: its layers' weights relative to the best
/// one's, and the best layer's colour (linear, 16 bits).
struct Stored {
    weights: [u8; MAX_LAYERS],
    best: u8,
    covered: bool,
    colour: [u16; 3],
}

impl Stored {
    const NO_BEST: u8 = u8::MAX;

    fn of(t: &Texel, best: usize) -> Stored {
        let scale = 255.0 / t.weights[best].max(1e-12);
        Stored {
            weights: {
                let w = |i: usize| (t.weights[i] * scale + 0.5) as u8;
                [w(0), w(1), w(2), w(3)]
            },
            best: best as u8,
            covered: true,
            colour: {
                let c = |i: usize| (t.colours[best][i].clamp(0.0, 1.0) * 65535.0 + 0.5) as u16;
                [c(0), c(1), c(2)]
            },
        }
    }

    fn empty(covered: bool) -> Stored {
        Stored {
            weights: [0; MAX_LAYERS],
            best: Self::NO_BEST,
            covered,
            colour: [0; 3],
        }
    }

    fn best(&self) -> Option<usize> {
        (self.best != Self::NO_BEST).then_some(self.best as usize)
    }
}

/// What one band of CELL rows yields in pass 1.
struct Band {
    texels: Vec<Stored>,
    /// Per cell of the band's row and layer: the sums of weight and of
    /// weighted linear colour.
    cells: Vec<[f32; 4]>,
    /// The weighted colours of the first two photos where both see well.
    overlap: [[f64; 3]; 2],
    overlap_weight: f64,
    /// Per photo (the first two) and channel, how many of the texels it
    /// gave have each level of linear colour.
    levels: [[[u32; LEVELS]; 3]; 2],
}

impl Band {
    /// Adds `t`'s colours to the sums that match the photos, where the
    /// first two photos both see it well.
    fn add_overlap(&mut self, t: &Texel, photos: usize) {
        let m = t.weights[0].min(t.weights[1]);
        if photos < 2 || m <= 0.1 {
            return;
        }
        for (s, c) in self.overlap.iter_mut().zip(&t.colours) {
            for i in 0..3 {
                s[i] += m as f64 * c[i] as f64;
            }
        }
        self.overlap_weight += m as f64;
    }

    /// Counts the texels each of the first two of `photos` gave by level of
    /// linear colour.
    fn count_levels(&mut self, photos: usize) {
        for t in &self.texels {
            if let Some(best) = t.best().filter(|&b| b < photos.min(2)) {
                for (c, &v) in t.colour.iter().enumerate() {
                    self.levels[best][c][(v as usize * LEVELS) >> 16] += 1;
                }
            }
        }
    }

    fn new(n: usize, cells: usize, layers: usize) -> Band {
        Band {
            texels: Vec::with_capacity(n * CELL),
            cells: vec![[0.0; 4]; cells * layers],
            overlap: [[0.0; 3]; 2],
            overlap_weight: 0.0,
            levels: [[[0; LEVELS]; 3]; 2],
        }
    }
}

/// How each photo sees the head, by layer (each photo direct, then each
/// photo seeing the mirror image of the point): per triangle, where it
/// falls in the photo, its depth there and its weight from the viewing
/// angle and the pixel density, as affine functions of the texel's
/// position (a triangle spans a few pixels, so the projection is as good
/// as linear over it). A texel evaluates these, then looks up what only a
/// pixel can tell: whether a nearer surface hides it, how near the
/// silhouette it is, and its colour.
struct Sampler<'a> {
    photos: &'a [Photo<'a>],
    layers: usize,
    /// Per triangle, the texel position its planes are taken about (its
    /// first UV corner).
    origins: Vec<[f32; 2]>,
    /// Per triangle and layer (row-major), photo x, y, depth and weight at
    /// the origin and their steps per texel right and down; `None` where
    /// the layer gives the triangle no weight.
    planes: Vec<Option<[[f32; 4]; 3]>>,
    depth: Vec<depth::DepthMap>,
    background: Vec<background::Background>,
    linear: [f32; 256],
}

impl<'a> Sampler<'a> {
    fn new(
        triangles: &[[u32; 3]],
        vertices: &'a [Point3<f64>],
        photos: &'a [Photo<'a>],
        mirror: Option<&Plane>,
        atlas: &atlas::Atlas,
    ) -> Self {
        let (lo, hi) = vertices.iter().fold(
            (Vector3::repeat(f64::MAX), Vector3::repeat(f64::MIN)),
            |(lo, hi), p| (lo.inf(&p.coords), hi.sup(&p.coords)),
        );
        let head = Point3::from((lo + hi) / 2.0);
        let tolerance = 0.02 * (hi - lo).norm();
        let depth: Vec<depth::DepthMap> = photos
            .par_iter()
            .map(|p| {
                depth::DepthMap::new(
                    &p.camera,
                    vertices,
                    triangles,
                    [p.image.width(), p.image.height()],
                    tolerance,
                )
            })
            .collect();
        let background = photos
            .par_iter()
            .zip(&depth)
            .map(|(p, d)| background::Background::new(p.image, &d.around, &d.within))
            .collect();
        // The weights' scale: the densest photo's density at the head's centre.
        let densest = photos
            .iter()
            .map(|p| p.camera.fx / p.camera.depth(&head).max(1e-12))
            .fold(0.0, f64::max);
        let norm = 1.0 / (densest * densest).max(1e-300);
        let normals = vertex_normals(vertices, triangles);
        let view = |photo: &Photo, p: &Point3<f64>, n: &Vector3<f64>| -> [f64; 4] {
            let cam = photo.camera.point_in_camera(p);
            if cam.z <= 0.0 {
                return [0.0; 4];
            }
            let towards = (photo.camera.centre_in_rig() - p).normalize();
            let cos = n.dot(&towards);
            let angle = ((cos - GRAZING_COS) / (1.0 - GRAZING_COS)).max(0.0).powi(2);
            let density = (photo.camera.fx / cam.z).powi(2) * norm;
            [
                photo.camera.fx * cam.x / cam.z + photo.camera.cx,
                photo.camera.fy * cam.y / cam.z + photo.camera.cy,
                cam.z,
                angle * density,
            ]
        };
        // Per layer, per vertex: photo x, y, depth and weight.
        let mut seen: Vec<Vec<[f64; 4]>> = photos
            .iter()
            .map(|photo| {
                vertices
                    .iter()
                    .zip(&normals)
                    .map(|(p, n)| view(photo, p, n))
                    .collect()
            })
            .collect();
        if let Some(plane) = mirror {
            for photo in photos {
                seen.push(
                    vertices
                        .iter()
                        .zip(&normals)
                        .map(|(p, n)| {
                            let nq = n - plane.normal * (2.0 * n.dot(&plane.normal));
                            view(photo, &plane.reflect(p), &nq)
                        })
                        .collect(),
                );
            }
        }
        let layers = seen.len();
        let corners: Vec<[[f64; 2]; 3]> = (0..triangles.len()).map(|t| atlas.corners(t)).collect();
        let planes = triangles
            .par_iter()
            .zip(&corners)
            .flat_map_iter(|(t, corners)| {
                seen.iter().map(move |seen| {
                    let values = t.map(|i| seen[i as usize]);
                    values
                        .iter()
                        .any(|v| v[3] > 0.0)
                        .then(|| affine(*corners, values))
                })
            })
            .collect();
        Sampler {
            photos,
            layers,
            origins: corners.iter().map(|c| c[0].map(|v| v as f32)).collect(),
            planes,
            depth,
            background,
            linear: linear_table(),
        }
    }

    /// The texel at texel position `centre` of triangle `t`: each layer's
    /// weight and colour.
    fn texel(&self, t: usize, centre: [f32; 2]) -> Texel {
        let o = self.origins[t];
        let mut s = Scratch::default();
        s.covered.push((t, [centre[0] - o[0], centre[1] - o[1]]));
        let mut out = Vec::new();
        self.covered(&mut out, &mut s);
        out.pop().unwrap_or(Texel::EMPTY)
    }

    /// The covered texels of row `y`, whose triangles are `triangles`
    /// (one per texel, [`atlas::NONE`] where none covers it), in order:
    /// each as [`Sampler::texel`] gives it. Each layer is sampled over the
    /// whole row a step at a time (where it falls, whether it is seen, its
    /// colour), so that the steps of neighbouring texels overlap in the
    /// processor instead of waiting on each other's memory reads.
    fn row(&self, triangles: &[u32], y: usize, out: &mut Vec<Texel>, s: &mut Scratch) {
        let cy = y as f32 + 0.5;
        s.covered.clear();
        for (x, &t) in triangles.iter().enumerate() {
            if t != atlas::NONE {
                let o = self.origins[t as usize];
                s.covered
                    .push((t as usize, [x as f32 + 0.5 - o[0], cy - o[1]]));
            }
        }
        self.covered(out, s);
    }

    /// Each texel of `s.covered`, into `out` in order: its photos direct,
    /// and where they see too little, mirrored.
    fn covered(&self, out: &mut Vec<Texel>, s: &mut Scratch) {
        let photos = self.photos.len();
        out.clear();
        out.resize(s.covered.len(), Texel::EMPTY);
        s.at.clear();
        s.at.extend((0..s.covered.len() as u32).map(|i| (i, 1.0)));
        for k in 0..photos {
            self.layer_along(k, k, s, out);
        }
        if self.layers > photos {
            s.at.clear();
            for (i, t) in out.iter().enumerate() {
                let mut direct = 0.0;
                for &w in &t.weights[..photos] {
                    direct += w;
                }
                if direct < MIRROR_BELOW {
                    s.at.push((i as u32, 1.0 - direct / MIRROR_BELOW));
                }
            }
            for k in 0..photos {
                self.layer_along(photos + k, k, s, out);
            }
        }
        for t in out.iter_mut() {
            t.choose_best(2 * photos);
        }
    }

    /// Layer `j` (of photo `k`) sampled at the texels `s.at`, into `out`,
    /// a step at a time: where each falls in the photo, whether a nearer
    /// surface hides it, how near the silhouette it is, and its colour.
    fn layer_along(&self, j: usize, k: usize, s: &mut Scratch, out: &mut [Texel]) {
        s.views.clear();
        for &(i, share) in &s.at {
            let (t, d) = s.covered[i as usize];
            let Some([at, right, down]) = &self.planes[t * self.layers + j] else {
                continue;
            };
            let along = |c: usize| at[c] + right[c] * d[0] + down[c] * d[1];
            let w = along(3);
            if w > 0.0 {
                s.views.push((i, [along(0), along(1), along(2), share * w]));
            }
        }
        s.seen.clear();
        s.seen.extend(
            s.views
                .iter()
                .map(|(_, [x, y, z, _])| self.depth[k].weight(*x as f64, *y as f64, *z as f64)),
        );
        let img = self.photos[k].image;
        for (&(i, [x, y, _, w]), &seen) in s.views.iter().zip(&s.seen) {
            if seen <= 0.0 {
                continue;
            }
            let (colour, taps) = self.colour(img, x, y);
            let keep = taps
                .iter()
                .map(|&t| self.background[k].keep(t))
                .fold(1.0, f32::min);
            let texel = &mut out[i as usize];
            texel.weights[j] = w * seen * keep;
            texel.colours[j] = colour;
        }
    }

    /// The photo's linear colour at pixel position `(x, y)`, bilinear, and
    /// the four pixels it is interpolated from.
    #[inline(always)]
    fn colour(&self, img: &RgbaImage, x: f32, y: f32) -> ([f32; 3], [[u8; 4]; 4]) {
        let (w, h) = (img.width() as usize, img.height() as usize);
        let fx = (x - 0.5).clamp(0.0, (w - 1) as f32);
        let fy = (y - 0.5).clamp(0.0, (h - 1) as f32);
        let (x0, y0) = (fx as usize, fy as usize);
        let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
        let (tx, ty) = (fx - x0 as f32, fy - y0 as f32);
        let (pixels, _) = img.as_raw().as_chunks::<4>();
        let tap = |x: usize, y: usize| pixels[y * w + x];
        let taps = [tap(x0, y0), tap(x1, y0), tap(x0, y1), tap(x1, y1)];
        // Written out, as in `fill::lerp`.
        let l = |i: usize| {
            let t = taps[i];
            [
                self.linear[t[0] as usize],
                self.linear[t[1] as usize],
                self.linear[t[2] as usize],
            ]
        };
        let top = fill::lerp(l(0), l(1), tx);
        let bottom = fill::lerp(l(2), l(3), tx);
        (fill::lerp(top, bottom, ty), taps)
    }
}

/// The values at a triangle's `corners` (texel positions) as an affine
/// function of the position: the value at the first corner and its steps
/// per texel right and down (flat at the mean on a degenerate triangle).
fn affine(corners: [[f64; 2]; 3], values: [[f64; 4]; 3]) -> [[f32; 4]; 3] {
    let [p0, p1, p2] = corners;
    let e1 = [p1[0] - p0[0], p1[1] - p0[1]];
    let e2 = [p2[0] - p0[0], p2[1] - p0[1]];
    let area = e1[0] * e2[1] - e1[1] * e2[0];
    if area.abs() < 1e-12 {
        let mean = std::array::from_fn(|i| (values.iter().map(|v| v[i]).sum::<f64>() / 3.0) as f32);
        return [mean, [0.0; 4], [0.0; 4]];
    }
    let [v0, v1, v2] = values;
    let step = |i: usize| {
        let (d1, d2) = (v1[i] - v0[i], v2[i] - v0[i]);
        [
            (d1 * e2[1] - d2 * e1[1]) / area,
            (d2 * e1[0] - d1 * e2[0]) / area,
        ]
    };
    let steps: [[f64; 2]; 4] = std::array::from_fn(step);
    [
        v0.map(|v| v as f32),
        steps.map(|s| s[0] as f32),
        steps.map(|s| s[1] as f32),
    ]
}
