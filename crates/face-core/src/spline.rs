//! An optional last step: a smooth 3D spline (the biharmonic radial basis
//! `phi(r) = r` plus an affine term, i.e. a thin-plate spline in 3D) that
//! carries the feature residuals left after the parts and the border onto
//! the whole mesh, so that every feature node lands on its target.
use nalgebra::{DMatrix, DVector, Point3, Vector3};

/// A fitted residual spline.
#[derive(Clone, Debug, PartialEq)]
pub struct ResidualSpline {
    centres: Vec<Point3<f64>>,
    /// One weight vector per centre, then the affine part (4 rows).
    coefficients: Vec<Vector3<f64>>,
}

impl ResidualSpline {
    /// Fits `f(centre_i) = residual_i`. `None` when the system is singular
    /// (fewer than four points in general position).
    pub fn fit(centres: &[Point3<f64>], residuals: &[Vector3<f64>]) -> Option<ResidualSpline> {
        let n = centres.len();
        if n < 4 || residuals.len() != n {
            return None;
        }
        let m = n + 4;
        let mut a = DMatrix::<f64>::zeros(m, m);
        for i in 0..n {
            for j in 0..n {
                a[(i, j)] = (centres[i] - centres[j]).norm();
            }
            let p = centres[i];
            for (c, v) in [p.x, p.y, p.z, 1.0].into_iter().enumerate() {
                a[(i, n + c)] = v;
                a[(n + c, i)] = v;
            }
        }
        let lu = a.lu();
        let mut coefficients = vec![Vector3::zeros(); m];
        for axis in 0..3 {
            let mut b = DVector::<f64>::zeros(m);
            for i in 0..n {
                b[i] = residuals[i][axis];
            }
            let x = lu.solve(&b)?;
            for i in 0..m {
                coefficients[i][axis] = x[i];
            }
        }
        coefficients
            .iter()
            .all(|c| c.iter().all(|v| v.is_finite()))
            .then(|| ResidualSpline {
                centres: centres.to_vec(),
                coefficients,
            })
    }

    /// The weight of each centre and the affine part `(A, a)`, `A x + a`.
    pub fn coefficients(&self) -> (&[Vector3<f64>], nalgebra::Matrix3<f64>, Vector3<f64>) {
        let n = self.centres.len();
        let a = &self.coefficients[n..];
        (
            &self.coefficients[..n],
            nalgebra::Matrix3::from_columns(&[a[0], a[1], a[2]]),
            a[3],
        )
    }

    /// The spline's derivative (Jacobian) at `p`.
    pub fn jacobian(&self, p: &Point3<f64>) -> nalgebra::Matrix3<f64> {
        let n = self.centres.len();
        let mut j = nalgebra::Matrix3::zeros();
        for (c, w) in self.centres.iter().zip(&self.coefficients) {
            let d = p - c;
            let r = d.norm();
            if r > 1e-12 {
                j += w * (d / r).transpose();
            }
        }
        let a = &self.coefficients[n..];
        j + nalgebra::Matrix3::from_columns(&[a[0], a[1], a[2]])
    }

    /// The spline's displacement at `p`.
    pub fn at(&self, p: &Point3<f64>) -> Vector3<f64> {
        let n = self.centres.len();
        let mut d = Vector3::zeros();
        for (c, w) in self.centres.iter().zip(&self.coefficients) {
            d += w * (p - c).norm();
        }
        let a = &self.coefficients[n..];
        d + a[0] * p.x + a[1] * p.y + a[2] * p.z + a[3]
    }
}

/// A spline laid out for fast evaluation on many points: centres and
/// weights in `f32` lanes of eight, so that the compiler can vectorise the
/// distance computations (about a nanosecond per centre and point).
#[derive(Clone, Debug)]
pub struct SplineLanes {
    /// Per lane block: centre x, y, z and weight x, y, z.
    blocks: Vec<[[f32; LANES]; 6]>,
    affine: [Vector3<f64>; 4],
}

const LANES: usize = 8;

impl SplineLanes {
    /// Packs a spline.
    pub fn new(spline: &ResidualSpline) -> SplineLanes {
        let n = spline.centres.len();
        let mut blocks = vec![[[0f32; LANES]; 6]; n.div_ceil(LANES)];
        for (i, (c, w)) in spline.centres.iter().zip(&spline.coefficients).enumerate() {
            let b = &mut blocks[i / LANES];
            let l = i % LANES;
            for a in 0..3 {
                b[a][l] = c[a] as f32;
                b[3 + a][l] = w[a] as f32;
            }
        }
        let a = &spline.coefficients[n..];
        SplineLanes {
            blocks,
            affine: [a[0], a[1], a[2], a[3]],
        }
    }

    /// The spline's displacement at `p` (to `f32` precision in the radial part).
    #[inline]
    pub fn at(&self, p: &Point3<f64>) -> Vector3<f64> {
        let (px, py, pz) = (p.x as f32, p.y as f32, p.z as f32);
        let mut acc = [[0f32; LANES]; 3];
        for b in &self.blocks {
            for l in 0..LANES {
                let (dx, dy, dz) = (px - b[0][l], py - b[1][l], pz - b[2][l]);
                let r = (dx * dx + dy * dy + dz * dz).sqrt();
                acc[0][l] += b[3][l] * r;
                acc[1][l] += b[4][l] * r;
                acc[2][l] += b[5][l] * r;
            }
        }
        let sum = |a: &[f32; LANES]| a.iter().map(|v| *v as f64).sum::<f64>();
        let a = &self.affine;
        Vector3::new(sum(&acc[0]), sum(&acc[1]), sum(&acc[2]))
            + a[0] * p.x
            + a[1] * p.y
            + a[2] * p.z
            + a[3]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolates_its_centres() {
        let c = [
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(1.0, 0.0, 0.0),
            Point3::new(0.0, 1.0, 0.0),
            Point3::new(0.0, 0.0, 1.0),
            Point3::new(1.0, 1.0, 1.0),
        ];
        let r: Vec<_> = (0..5)
            .map(|i| Vector3::new(i as f64 * 0.1, -0.05, 0.02 * i as f64))
            .collect();
        let s = ResidualSpline::fit(&c, &r).unwrap();
        for (p, v) in c.iter().zip(&r) {
            assert!((s.at(p) - v).norm() < 1e-12);
        }
        // An affine field is reproduced exactly everywhere.
        let affine: Vec<_> = c
            .iter()
            .map(|p| Vector3::new(p.x * 0.1, p.y - p.z, 0.3))
            .collect();
        let s = ResidualSpline::fit(&c, &affine).unwrap();
        let q = Point3::new(0.3, 0.7, -0.2);
        assert!((s.at(&q) - Vector3::new(0.03, 0.9, 0.3)).norm() < 1e-10);
        let lanes = SplineLanes::new(&ResidualSpline::fit(&c, &r).unwrap());
        let exact = ResidualSpline::fit(&c, &r).unwrap();
        assert!((lanes.at(&q) - exact.at(&q)).norm() < 1e-6);
    }
}
