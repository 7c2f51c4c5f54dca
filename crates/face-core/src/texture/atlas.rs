//! One texture for a UV layout that may span several unit tiles (UDIMs:
//! the shipped head keeps its face in tile 0 and the back of the head in
//! tile 1): the tiles side by side in one image, and which triangle covers
//! each texel, a band of rows at a time (so no image-sized index is made).
use crate::model::MeshUvs;

/// The texel covered by no triangle.
pub(crate) const NONE: u32 = u32::MAX;

/// The UV layout packed into one image of `size` x `size` texels, its
/// triangles sorted into the bands of rows they reach.
pub(crate) struct Atlas {
    /// The packed UVs (OBJ convention: v up), one per corner as `uvs`.
    pub uvs: MeshUvs,
    /// The image's side, in texels.
    pub size: u32,
    /// Rows per band.
    rows: usize,
    /// Per triangle, its corners in texel coordinates (x right, y down,
    /// texel centres at +0.5).
    corners: Vec<[[f64; 2]; 3]>,
    /// Per band, the triangles that may cover its texels, ascending.
    bands: Vec<Vec<u32>>,
}

/// One band's texels: which triangle covers each.
pub(crate) struct Band {
    /// For each texel of the band (row-major from its first row), the
    /// triangle whose UV triangle holds its centre (the last of them in
    /// the mesh), or [`NONE`].
    pub triangle: Vec<u32>,
    /// The texels (the band's row-major index, ascending) that another
    /// triangle's UVs hold too, and that triangle (a layout whose two
    /// halves of the face share their UVs: the caller keeps whichever the
    /// photos see better). None on the shipped head.
    pub other: Vec<(u32, u32)>,
}

impl Atlas {
    /// Packs `uvs` into one image of `size` x `size` texels, in bands of
    /// `rows` rows.
    pub fn new(uvs: &MeshUvs, size: u32, rows: usize) -> Atlas {
        let uvs = pack(uvs);
        let s = size as f64;
        let corners: Vec<[[f64; 2]; 3]> = uvs
            .triangles
            .iter()
            .map(|t| {
                t.map(|i| {
                    let [u, v] = uvs.texcoords[i as usize];
                    [u as f64 * s, (1.0 - v as f64) * s]
                })
            })
            .collect();
        let mut bands = vec![Vec::new(); (size as usize).div_ceil(rows)];
        let last_band = bands.len() - 1;
        for (k, c) in corners.iter().enumerate() {
            let ys = c.map(|p| p[1]);
            let (lo, hi) = (ys[0].min(ys[1]).min(ys[2]), ys[0].max(ys[1]).max(ys[2]));
            if !(hi >= 0.0 && lo < s) {
                continue;
            }
            let band_of = |y: f64| (y.clamp(0.0, s - 1.0) as usize / rows).min(last_band);
            for band in &mut bands[band_of(lo)..=band_of(hi)] {
                band.push(k as u32);
            }
        }
        Atlas {
            uvs,
            size,
            rows,
            corners,
            bands,
        }
    }

    /// The texel coordinates of triangle `t`'s corners.
    pub fn corners(&self, t: usize) -> [[f64; 2]; 3] {
        self.corners[t]
    }

    /// Which triangle covers each texel of band `band`.
    pub fn band(&self, band: usize) -> Band {
        let n = self.size as usize;
        let top = band * self.rows;
        let height = self.rows.min(n.saturating_sub(top));
        let mut triangle = vec![NONE; n * height];
        let mut other = Vec::new();
        for &k in &self.bands[band] {
            // The triangle moved into the band's own rows.
            let shifted = self.corners[k as usize].map(|p| [p[0], p[1] - top as f64]);
            for_each_pixel(shifted, [n, height], |x, y, _| {
                let texel = y * n + x;
                if triangle[texel] != NONE {
                    other.push((texel as u32, triangle[texel]));
                }
                triangle[texel] = k;
            });
        }
        // By texel, one each: the last found.
        other.reverse();
        other.sort_by_key(|&(texel, _)| texel);
        other.dedup_by_key(|&mut (texel, _)| texel);
        Band { triangle, other }
    }
}

/// `uvs` with its unit tiles (each triangle lies in the tile of its
/// centroid) packed side by side into the unit square, in a grid of as
/// many columns as rows or one more.
pub(crate) fn pack(uvs: &MeshUvs) -> MeshUvs {
    let tile_of = |t: &[u32; 3]| {
        let c = t.iter().fold([0.0f64; 2], |a, &i| {
            let uv = uvs.texcoords.get(i as usize).copied().unwrap_or([0.0; 2]);
            [a[0] + uv[0] as f64 / 3.0, a[1] + uv[1] as f64 / 3.0]
        });
        [c[0].floor() as i64, c[1].floor() as i64]
    };
    let mut tiles: Vec<[i64; 2]> = uvs.triangles.iter().map(tile_of).collect();
    tiles.sort_unstable();
    tiles.dedup();
    let columns = (tiles.len() as f64).sqrt().ceil().max(1.0) as usize;
    let rows = tiles.len().div_ceil(columns).max(1);
    // One packed UV per texcoord and tile (a texcoord on a tile's edge may
    // serve triangles of both tiles).
    let mut index = std::collections::HashMap::new();
    let mut texcoords = Vec::with_capacity(uvs.texcoords.len());
    let mut triangles = Vec::with_capacity(uvs.triangles.len());
    for t in &uvs.triangles {
        let tile = tile_of(t);
        let k = tiles.binary_search(&tile).unwrap_or(0);
        let (col, row) = ((k % columns) as f64, (k / columns) as f64);
        let mut corners = [0u32; 3];
        for (c, &i) in t.iter().enumerate() {
            corners[c] = *index.entry((i, k)).or_insert_with(|| {
                let uv = uvs.texcoords.get(i as usize).copied().unwrap_or([0.0; 2]);
                let u = (col + (uv[0] as f64 - tile[0] as f64).clamp(0.0, 1.0)) / columns as f64;
                // Rows of tiles run down the image, v up within a tile.
                let v = (rows as f64 - 1.0 - row + (uv[1] as f64 - tile[1] as f64).clamp(0.0, 1.0))
                    / rows as f64;
                texcoords.push([u as f32, v as f32]);
                texcoords.len() as u32 - 1
            });
        }
        triangles.push(corners);
    }
    MeshUvs {
        texcoords,
        triangles,
    }
}

/// Calls `each(x, y, weights)` for every pixel of a `w` x `h` grid whose
/// centre lies in the triangle (inclusive edges, so neighbours leave no
/// crack).
pub(crate) fn for_each_pixel(
    corners: [[f64; 2]; 3],
    [w, h]: [usize; 2],
    mut each: impl FnMut(usize, usize, [f64; 3]),
) {
    let [a, b, c] = corners;
    let lo = |i: usize| a[i].min(b[i]).min(c[i]);
    let hi = |i: usize| a[i].max(b[i]).max(c[i]);
    if !(hi(0) >= 0.0 && hi(1) >= 0.0 && lo(0) < w as f64 && lo(1) < h as f64) {
        return;
    }
    let x0 = (lo(0) - 0.5).ceil().max(0.0) as usize;
    let y0 = (lo(1) - 0.5).ceil().max(0.0) as usize;
    let x1 = ((hi(0) - 0.5).floor() as usize).min(w - 1);
    let y1 = ((hi(1) - 0.5).floor() as usize).min(h - 1);
    let area = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
    if area.abs() < 1e-12 {
        return;
    }
    let inv = 1.0 / area;
    for y in y0..=y1 {
        let py = y as f64 + 0.5;
        // Along the row each corner's weight is linear in x: only where all
        // three may be non-negative (with a pixel's margin for rounding)
        // is each pixel tested.
        let (ka, sa) = (
            (b[0] * (c[1] - py) - (b[1] - py) * c[0]) * inv,
            (b[1] - c[1]) * inv,
        );
        let (kb, sb) = (
            (c[0] * (a[1] - py) - (c[1] - py) * a[0]) * inv,
            (c[1] - a[1]) * inv,
        );
        let (mut from, mut to) = (x0 as f64, x1 as f64);
        for (k, slope) in [(ka, sa), (kb, sb), (1.0 - ka - kb, -sa - sb)] {
            if slope.abs() > 1e-6 {
                let x = -k / slope - 0.5;
                if slope > 0.0 {
                    from = from.max(x - 1.0);
                } else {
                    to = to.min(x + 1.0);
                }
            }
        }
        if !(from <= to) {
            continue;
        }
        for x in from.ceil() as usize..=to.floor() as usize {
            let px = x as f64 + 0.5;
            let wa = ((b[0] - px) * (c[1] - py) - (b[1] - py) * (c[0] - px)) * inv;
            let wb = ((c[0] - px) * (a[1] - py) - (c[1] - py) * (a[0] - px)) * inv;
            let wc = 1.0 - wa - wb;
            if wa >= -1e-9 && wb >= -1e-9 && wc >= -1e-9 {
                each(x, y, [wa, wb, wc]);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    impl Atlas {
        /// The bands' triangles and others for the whole image.
        fn whole(&self) -> (Vec<u32>, Vec<(u32, u32)>) {
            let n = self.size as usize;
            let mut triangle = Vec::new();
            let mut other = Vec::new();
            for band in 0..self.bands.len() {
                let b = self.band(band);
                let start = (band * self.rows * n) as u32;
                other.extend(b.other.iter().map(|&(k, t)| (k + start, t)));
                triangle.extend(b.triangle);
            }
            (triangle, other)
        }
    }

    #[test]
    fn a_triangle_covers_the_pixels_whose_centres_it_holds() {
        // Every pixel of the grid tested as `for_each_pixel` tests one,
        // against what it finds over its rows' spans: random triangles,
        // slivers, and corners on pixel centres (edges through them).
        let mut seed = 7u64;
        let mut random = |scale: f64| {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 * scale
        };
        let mut triangles = Vec::new();
        for _ in 0..300 {
            let centre = [random(40.0) - 4.0, random(40.0) - 4.0];
            let mut corner = || {
                [
                    centre[0] + random(12.0) - 6.0,
                    centre[1] + random(12.0) - 6.0,
                ]
            };
            triangles.push([corner(), corner(), corner()]);
        }
        triangles.push([[2.5, 2.5], [20.5, 2.5], [2.5, 20.5]]);
        triangles.push([[0.5, 0.0], [30.5, 1.0], [0.5, 1.0]]);
        triangles.push([[3.0, 3.0], [25.0, 25.1], [3.1, 3.0]]);
        let (w, h) = (32, 30);
        for corners in triangles {
            let mut found = Vec::new();
            for_each_pixel(corners, [w, h], |x, y, _| found.push((x, y)));
            let [a, b, c] = corners;
            let area = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
            let mut all = Vec::new();
            if area.abs() >= 1e-12 {
                for y in 0..h {
                    for x in 0..w {
                        let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
                        let wa = ((b[0] - px) * (c[1] - py) - (b[1] - py) * (c[0] - px)) / area;
                        let wb = ((c[0] - px) * (a[1] - py) - (c[1] - py) * (a[0] - px)) / area;
                        if wa >= -1e-9 && wb >= -1e-9 && 1.0 - wa - wb >= -1e-9 {
                            all.push((x, y));
                        }
                    }
                }
            }
            assert_eq!(found, all, "{corners:?}");
        }
    }

    #[test]
    fn two_tiles_go_side_by_side_and_every_texel_has_its_triangle() {
        // A unit square in tile 0 and the same square in tile 1.
        let uvs = MeshUvs {
            texcoords: vec![
                [0.0, 0.0],
                [1.0, 0.0],
                [1.0, 1.0],
                [0.0, 1.0],
                [1.0, 0.0],
                [2.0, 0.0],
                [2.0, 1.0],
                [1.0, 1.0],
            ],
            triangles: vec![[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7]],
        };
        let atlas = Atlas::new(&uvs, 64, 8);
        let (triangle, _) = atlas.whole();
        assert!(triangle.iter().all(|&t| t != NONE), "no gaps");
        // The left half is tile 0's, the right half tile 1's.
        assert!(triangle[10 * 64 + 5] < 2);
        assert!(triangle[10 * 64 + 40] >= 2);
        let u: Vec<f32> = atlas.uvs.texcoords.iter().map(|t| t[0]).collect();
        assert!(u.iter().all(|&u| (0.0..=1.0).contains(&u)));
        assert_eq!(
            atlas.uvs.texcoords[atlas.uvs.triangles[2][1] as usize],
            [1.0, 0.0]
        );
    }

    #[test]
    fn texels_two_triangles_share_name_the_other_once_in_order() {
        // Two triangles on the same UVs, as mirrored halves of a face are.
        let uvs = MeshUvs {
            texcoords: vec![[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]],
            triangles: vec![[0, 1, 2], [0, 1, 2], [0, 1, 2]],
        };
        // In bands of 7 rows, so that the last band is shorter.
        let atlas = Atlas::new(&uvs, 200, 7);
        let (triangle, other) = atlas.whole();
        let covered = triangle.iter().filter(|&&t| t != NONE).count();
        assert!(covered > 15_000, "{covered}");
        assert_eq!(other.len(), covered, "every covered texel has another");
        assert!(
            other.windows(2).all(|p| p[0].0 < p[1].0),
            "ascending, once each"
        );
        for &(k, t) in &other {
            assert_eq!(triangle[k as usize], 2, "the last triangle is kept");
            assert_eq!(t, 1, "the other is the one before it");
        }
    }
}
