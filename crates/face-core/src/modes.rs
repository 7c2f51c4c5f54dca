//! Shape modes: per-vertex offsets whose weighted sum, added to the generic
//! mesh, gives a person (`x_v = mesh_v + sum_k w_k B_kv`, `w_k ~ N(0, 1)`).
//!
//! Held quantised to 16 bits per coordinate, with one scale per mode: half
//! the memory of `f32` (the displacement of every vertex streams through
//! all of it on each adaptation), and a rounding error of at most
//! `max |B_k| / 65534` per mode (at most 0.2 um for the shipped head).
//! Stored the same way in the `face-modes/1` file (docs/formats.md).
use nalgebra::{Point3, Vector3};

/// The first bytes of a `face-modes/1` file.
pub const MAGIC: &[u8; 8] = b"FMODES01";

/// Shape modes of a mesh.
#[derive(Clone, Debug, PartialEq)]
pub struct Modes {
    count: usize,
    vertices: usize,
    /// `[vertex][xyz][mode]`, so one vertex's three dot products read
    /// contiguous memory.
    q: Vec<i16>,
    /// Per mode: the size of one quantisation step, in model units.
    step: Vec<f32>,
}

/// What is wrong with a modes file.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ModesError {
    /// The byte count does not fit the header or the mesh.
    #[error("{0}")]
    Size(String),
    /// A value is NaN or infinite (or a stored step is not positive).
    #[error("mode {0} holds a non-finite offset or a step that is not a positive number")]
    NonFinite(usize),
    /// No mode at all.
    #[error("the file holds no mode")]
    Empty,
}

impl Modes {
    /// Modes from `f32` offsets laid out `[mode][vertex][xyz]`.
    pub fn from_mode_major(
        count: usize,
        vertices: usize,
        data: &[f32],
    ) -> Result<Modes, ModesError> {
        if count == 0 {
            return Err(ModesError::Empty);
        }
        if data.len() != count * vertices * 3 {
            return Err(ModesError::Size(format!(
                "{} numbers are not {count} modes of {vertices} vertices",
                data.len()
            )));
        }
        let per_mode = vertices * 3;
        let mut step = Vec::with_capacity(count);
        for k in 0..count {
            let mode = &data[k * per_mode..(k + 1) * per_mode];
            if !mode.iter().all(|x| x.is_finite()) {
                return Err(ModesError::NonFinite(k));
            }
            let max = mode.iter().fold(0f32, |m, x| m.max(x.abs()));
            step.push(if max > 0.0 { max / 32767.0 } else { 1.0 });
        }
        let mut q = vec![0i16; count * per_mode];
        for k in 0..count {
            for i in 0..per_mode {
                let x = data[k * per_mode + i] / step[k];
                q[i * count + k] = x.round().clamp(-32767.0, 32767.0) as i16;
            }
        }
        Ok(Modes {
            count,
            vertices,
            q,
            step,
        })
    }

    /// Reads a `face-modes/1` file, or raw little-endian `f32` offsets laid
    /// out `[mode][vertex][xyz]` (as ICT-FaceKit and `numpy.tofile` write
    /// them), for a mesh of `vertices` vertices.
    pub fn from_bytes(bytes: &[u8], vertices: usize) -> Result<Modes, ModesError> {
        if bytes.starts_with(MAGIC) {
            let word = |at: usize| {
                bytes
                    .get(at..at + 4)
                    .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize)
            };
            let (Some(count), Some(n)) = (word(8), word(12)) else {
                return Err(ModesError::Size("the header is cut short".into()));
            };
            if count == 0 {
                return Err(ModesError::Empty);
            }
            if n != vertices {
                return Err(ModesError::Size(format!(
                    "the modes are for {n} vertices, the mesh has {vertices}"
                )));
            }
            let want = 16 + 4 * count as u128 + 6 * count as u128 * n as u128;
            if bytes.len() as u128 != want {
                return Err(ModesError::Size(format!(
                    "{} bytes, but {count} modes of {n} vertices take {want}",
                    bytes.len()
                )));
            }
            let step = f32s(&bytes[16..16 + 4 * count]);
            if let Some(k) = step.iter().position(|s| !(s.is_finite() && *s > 0.0)) {
                return Err(ModesError::NonFinite(k));
            }
            // The file is mode-major; memory is vertex-major.
            let per_mode = 3 * n;
            let data = &bytes[16 + 4 * count..];
            let mut q = vec![0i16; count * per_mode];
            // A transpose in blocks of values, so that both the reads and
            // the writes stay in cache (a plain one took 12 ms of a 25 ms start).
            const BLOCK: usize = 64;
            for start in (0..per_mode).step_by(BLOCK) {
                let end = (start + BLOCK).min(per_mode);
                for k in 0..count {
                    let row = &data[2 * (k * per_mode + start)..2 * (k * per_mode + end)];
                    for (i, b) in (start..end).zip(row.chunks_exact(2)) {
                        q[i * count + k] = i16::from_le_bytes([b[0], b[1]]);
                    }
                }
            }
            return Ok(Modes {
                count,
                vertices,
                q,
                step,
            });
        }
        let per_mode = 12 * vertices;
        if vertices == 0 || bytes.is_empty() || !bytes.len().is_multiple_of(per_mode) {
            return Err(ModesError::Size(format!(
                "{} bytes are neither a face-modes/1 file nor whole f32 modes of {vertices} vertices ({per_mode} bytes each)",
                bytes.len()
            )));
        }
        Modes::from_mode_major(bytes.len() / per_mode, vertices, &f32s(bytes))
    }

    /// The `face-modes/1` bytes: magic, mode count and vertex count (`u32`),
    /// one `f32` step per mode, then `i16` values `[mode][vertex][xyz]`, all
    /// little-endian.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(16 + 4 * self.count + 2 * self.q.len());
        out.extend_from_slice(MAGIC);
        out.extend_from_slice(&(self.count as u32).to_le_bytes());
        out.extend_from_slice(&(self.vertices as u32).to_le_bytes());
        for s in &self.step {
            out.extend_from_slice(&s.to_le_bytes());
        }
        for k in 0..self.count {
            for i in 0..3 * self.vertices {
                out.extend_from_slice(&self.q[i * self.count + k].to_le_bytes());
            }
        }
        out
    }

    /// Number of modes.
    pub fn count(&self) -> usize {
        self.count
    }

    /// Number of vertices.
    pub fn vertices(&self) -> usize {
        self.vertices
    }

    /// The first `k` modes only (modes are ordered by importance).
    pub fn truncated(&self, k: usize) -> Modes {
        let k = k.min(self.count);
        let q = self
            .q
            .chunks_exact(self.count)
            .flat_map(|row| row[..k].iter().copied())
            .collect();
        Modes {
            count: k,
            vertices: self.vertices,
            q,
            step: self.step[..k].to_vec(),
        }
    }

    /// Mode `k`'s offset at vertex `v`.
    pub fn offset(&self, k: usize, v: usize) -> Vector3<f64> {
        let at = |c: usize| self.q[(3 * v + c) * self.count + k] as f64 * self.step[k] as f64;
        Vector3::new(at(0), at(1), at(2))
    }

    /// The weights in the quantised units: `w_k * step_k`, so that a
    /// vertex's offset is a plain dot product with its stored integers.
    /// Missing weights (fewer than the modes) count as zero.
    pub(crate) fn scaled(&self, weights: &[f64]) -> Vec<f32> {
        self.step
            .iter()
            .enumerate()
            .map(|(k, s)| (weights.get(k).copied().unwrap_or(0.0) * *s as f64) as f32)
            .collect()
    }

    /// `sum_k w_k B_kv`, with `scaled` from [`Modes::scaled`].
    #[inline]
    pub(crate) fn displacement(&self, v: usize, scaled: &[f32]) -> Vector3<f64> {
        let n = self.count;
        let row = &self.q[3 * v * n..3 * (v + 1) * n];
        let dot = |r: &[i16]| {
            // Eight lanes, so that the compiler vectorises the sum.
            let mut acc = [0f32; 8];
            let (body, tail) = r.split_at(r.len() / 8 * 8);
            let (wb, wt) = scaled.split_at(body.len());
            for (q, w) in body.chunks_exact(8).zip(wb.chunks_exact(8)) {
                for l in 0..8 {
                    acc[l] += q[l] as f32 * w[l];
                }
            }
            let mut sum: f32 = acc.iter().sum();
            for (q, w) in tail.iter().zip(wt) {
                sum += *q as f32 * w;
            }
            sum as f64
        };
        Vector3::new(dot(&row[..n]), dot(&row[n..2 * n]), dot(&row[2 * n..]))
    }

    /// `positions + sum_k w_k B_k`, vertex by vertex.
    pub fn apply(&self, positions: &[Point3<f64>], weights: &[f64]) -> Vec<Point3<f64>> {
        let scaled = self.scaled(weights);
        crate::border::shaped(positions, (self, &scaled), &crate::border::Affine::IDENTITY)
    }
}

/// Little-endian `f32`s (a trailing partial number is ignored).
pub(crate) fn f32s(bytes: &[u8]) -> Vec<f32> {
    bytes
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(count: usize, vertices: usize) -> Vec<f32> {
        (0..count * vertices * 3)
            .map(|i| ((i * 7919) % 1000) as f32 / 300.0 - 1.5)
            .collect()
    }

    #[test]
    fn quantisation_error_is_below_half_a_step() {
        let data = sample(11, 40);
        let m = Modes::from_mode_major(11, 40, &data).unwrap();
        for k in 0..11 {
            let max = data[k * 120..(k + 1) * 120]
                .iter()
                .fold(0f32, |a, x| a.max(x.abs()));
            for v in 0..40 {
                let d = m.offset(k, v);
                for c in 0..3 {
                    let e = (d[c] - data[k * 120 + 3 * v + c] as f64).abs();
                    assert!(e <= max as f64 / 32767.0 * 0.51, "{e}");
                }
            }
        }
    }

    #[test]
    fn file_round_trip_and_raw_f32() {
        let data = sample(11, 40);
        let m = Modes::from_mode_major(11, 40, &data).unwrap();
        assert_eq!(Modes::from_bytes(&m.to_bytes(), 40).unwrap(), m);
        let raw: Vec<u8> = data.iter().flat_map(|x| x.to_le_bytes()).collect();
        assert_eq!(Modes::from_bytes(&raw, 40).unwrap(), m);
        assert!(Modes::from_bytes(&m.to_bytes(), 41).is_err());
        assert!(Modes::from_bytes(&raw[..raw.len() - 4], 40).is_err());
        let mut cut = m.to_bytes();
        cut.pop();
        assert!(Modes::from_bytes(&cut, 40).is_err());
        assert!(Modes::from_bytes(&MAGIC[..], 40).is_err());
        let mut none = MAGIC.to_vec();
        none.extend_from_slice(&0u32.to_le_bytes());
        none.extend_from_slice(&40u32.to_le_bytes());
        assert_eq!(Modes::from_bytes(&none, 40), Err(ModesError::Empty));
        let mut huge = MAGIC.to_vec();
        huge.extend_from_slice(&u32::MAX.to_le_bytes());
        huge.extend_from_slice(&40u32.to_le_bytes());
        assert!(matches!(
            Modes::from_bytes(&huge, 40),
            Err(ModesError::Size(_))
        ));
    }

    #[test]
    fn displacement_is_the_weighted_sum() {
        let m = Modes::from_mode_major(11, 40, &sample(11, 40)).unwrap();
        let w: Vec<f64> = (0..11).map(|k| 0.3 * k as f64 - 1.0).collect();
        let out = m.apply(&vec![Point3::origin(); 40], &w);
        for (v, p) in out.iter().enumerate() {
            let want: Vector3<f64> = (0..11).map(|k| m.offset(k, v) * w[k]).sum();
            assert!((p.coords - want).norm() < 1e-5, "{v}");
        }
        // Fewer weights than modes: the rest count as zero.
        let short = m.apply(&vec![Point3::origin(); 40], &w[..3]);
        let want = m.truncated(3).apply(&vec![Point3::origin(); 40], &w[..3]);
        assert!(short.iter().zip(&want).all(|(a, b)| (a - b).norm() < 1e-6));
        let t = m.truncated(4);
        assert_eq!(t.count(), 4);
        assert_eq!(t.offset(3, 7), m.offset(3, 7));
    }
}
