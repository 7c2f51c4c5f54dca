//! The face's plane of bilateral symmetry, fitted jointly to the midline
//! points and the left/right pairs, and the rules that use it to place a
//! point seen in one photo only.
use nalgebra::{Point3, Vector3};

use crate::triangulate::Ray;

/// A plane `normal . p = offset` with a unit normal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    /// Unit normal (for a face: towards the subject's left).
    pub normal: Vector3<f64>,
    /// Signed distance of the plane from the origin along `normal`.
    pub offset: f64,
}

impl Plane {
    /// Signed distance of `p` from the plane.
    pub fn distance(&self, p: &Point3<f64>) -> f64 {
        self.normal.dot(&p.coords) - self.offset
    }

    /// The mirror image of `p` across the plane.
    pub fn reflect(&self, p: &Point3<f64>) -> Point3<f64> {
        p - self.normal * (2.0 * self.distance(p))
    }

    /// Where a ray meets the plane; `None` when it runs (nearly) parallel to
    /// it (within 3 degrees) or meets it behind its origin.
    pub fn intersect(&self, ray: &Ray) -> Option<Point3<f64>> {
        let along = self.normal.dot(&ray.direction);
        if along.abs() < 0.05 {
            return None;
        }
        let t = -self.distance(&ray.origin) / along;
        (t > 0.0).then(|| ray.origin + ray.direction * t)
    }

    /// The plane carried through a similarity `x -> s R x + t`.
    pub fn transformed(
        &self,
        rotation: &nalgebra::Matrix3<f64>,
        scale: f64,
        translation: &Vector3<f64>,
    ) -> Plane {
        let normal = rotation * self.normal;
        Plane {
            normal,
            offset: self.offset * scale + normal.dot(translation),
        }
    }
}

/// What the symmetry plane is fitted to.
#[derive(Clone, Debug, Default)]
pub struct SymmetryData {
    /// Points on the midline (their mirror image is themselves).
    pub midline: Vec<Point3<f64>>,
    /// Left/right pairs whose both points are known.
    pub pairs: Vec<(Point3<f64>, Point3<f64>)>,
    /// A known point and the ray on which its counterpart lies.
    pub point_and_ray: Vec<(Point3<f64>, Ray)>,
}

impl SymmetryData {
    fn constraint_count(&self) -> usize {
        self.midline.len() + 3 * self.pairs.len() + 2 * self.point_and_ray.len()
    }
}

/// Fits the plane that makes the data most symmetric, starting from
/// `initial`: it minimises, in rig units,
/// - for a midline point, the distance to its own mirror image (`2 |n.p - d|`),
/// - for a known pair, the distance between one point's mirror image and the other,
/// - for a point and a ray, the distance from the point's mirror image to the ray.
///
/// Returns `initial` unchanged when the data hold fewer than four scalar
/// constraints (the plane has three degrees of freedom) or the solve fails.
pub fn fit_symmetry_plane(initial: Plane, data: &SymmetryData) -> Plane {
    if data.constraint_count() < 4 {
        return initial;
    }
    let n0 = initial.normal.normalize();
    let e1 = n0
        .cross(&if n0.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        })
        .normalize();
    let e2 = n0.cross(&e1);
    let plane_of = |x: &Vector3<f64>| {
        let normal = (n0 + e1 * x[0] + e2 * x[1]).normalize();
        Plane {
            normal,
            offset: initial.offset + x[2],
        }
    };
    let (x, ok) = crate::small_lm::minimize3(Vector3::zeros(), |x, out| {
        out.clear();
        let plane = plane_of(x);
        out.extend(data.midline.iter().map(|p| 2.0 * plane.distance(p)));
        for (a, b) in &data.pairs {
            out.extend((plane.reflect(a) - b).iter());
        }
        for (a, ray) in &data.point_and_ray {
            let m = plane.reflect(a) - ray.origin;
            out.extend((m - ray.direction * m.dot(&ray.direction)).iter());
        }
    });
    if ok { plane_of(&x) } else { initial }
}

/// The plane of a model from its own feature nodes (every pair known).
/// The normal points from the right node of each pair to the left one.
pub fn model_plane(midline: &[Point3<f64>], pairs: &[(Point3<f64>, Point3<f64>)]) -> Option<Plane> {
    let mut normal = pairs
        .iter()
        .map(|(r, l)| (l - r).normalize())
        .sum::<Vector3<f64>>();
    if normal.norm() < 1e-9 {
        return None;
    }
    normal.normalize_mut();
    let centres: Vec<Point3<f64>> = midline
        .iter()
        .copied()
        .chain(pairs.iter().map(|(r, l)| nalgebra::center(r, l)))
        .collect();
    let offset = centres.iter().map(|c| normal.dot(&c.coords)).sum::<f64>() / centres.len() as f64;
    let data = SymmetryData {
        midline: midline.to_vec(),
        pairs: pairs.to_vec(),
        point_and_ray: Vec::new(),
    };
    Some(fit_symmetry_plane(Plane { normal, offset }, &data))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_a_tilted_plane_from_points_and_rays() {
        let truth = Plane {
            normal: Vector3::new(0.99, 0.1, -0.08).normalize(),
            offset: 7.0,
        };
        let right = [
            Point3::new(2.0, 1.0, 3.0),
            Point3::new(1.5, -2.0, 4.0),
            Point3::new(3.0, 3.0, 1.0),
            Point3::new(2.5, 0.0, 5.0),
        ];
        let midline = [
            Point3::new(7.0, 0.0, 0.0),
            Point3::new(7.0, 5.0, 2.0),
            Point3::new(7.0, -4.0, 3.0),
        ]
        .map(|p| p - truth.normal * truth.distance(&p));
        let camera = Point3::new(10.0, 0.0, -100.0);
        let rays: Vec<_> = right
            .iter()
            .map(|p| {
                let left = truth.reflect(p);
                (
                    *p,
                    Ray {
                        origin: camera,
                        direction: (left - camera).normalize(),
                    },
                )
            })
            .collect();
        let start = Plane {
            normal: Vector3::x(),
            offset: 6.0,
        };
        let data = SymmetryData {
            midline: midline.to_vec(),
            pairs: vec![],
            point_and_ray: rays,
        };
        let fit = fit_symmetry_plane(start, &data);
        assert!((fit.normal - truth.normal).norm() < 1e-6, "{:?}", fit);
        assert!((fit.offset - truth.offset).abs() < 1e-6);
    }

    #[test]
    fn reflection_and_intersection() {
        let plane = Plane {
            normal: Vector3::x(),
            offset: 2.0,
        };
        assert_eq!(
            plane.reflect(&Point3::new(5.0, 1.0, 1.0)),
            Point3::new(-1.0, 1.0, 1.0)
        );
        let ray = Ray {
            origin: Point3::new(0.0, 0.0, 0.0),
            direction: Vector3::new(1.0, 0.0, 1.0).normalize(),
        };
        assert!((plane.intersect(&ray).unwrap() - Point3::new(2.0, 0.0, 2.0)).norm() < 1e-12);
        let parallel = Ray {
            origin: Point3::origin(),
            direction: Vector3::z(),
        };
        assert!(plane.intersect(&parallel).is_none());
    }

    #[test]
    fn transformed_plane_follows_its_points() {
        let plane = Plane {
            normal: Vector3::new(0.0, 0.6, 0.8),
            offset: 3.0,
        };
        let r = crate::rigid::euler_rotation(0.3, -0.2, 0.9);
        let (s, t) = (1.7, Vector3::new(4.0, -1.0, 2.0));
        let moved = plane.transformed(&r, s, &t);
        let p = Point3::new(1.0, 2.0, 0.75); // on the plane: 1.2 + 0.6 ... check below
        let on = p - plane.normal * plane.distance(&p);
        let q = Point3::from(r * on.coords * s + t);
        assert!(moved.distance(&q).abs() < 1e-12);
    }
}
