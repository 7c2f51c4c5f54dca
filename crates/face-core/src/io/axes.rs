//! A mesh's axes: the model frame is +y up, +z out of the face and +x to
//! the subject's left (glTF's, and what `--frame model` writes). A
//! definition whose mesh is otherwise says so (`axes = { up = "+z",
//! forward = "-y" }`) and the mesh is turned on loading; either way the
//! features are checked against the axes, so that a z-up or mirrored mesh
//! is an error that says what to write rather than a head lying on its
//! back.
use nalgebra::{Matrix3, Point3, Vector3};

use crate::model::Feature;

/// The rotation taking the mesh's declared `up` and `forward` (`"+y"`,
/// `"-z"`, ...) to +y and +z.
pub fn rotation(up: &str, forward: &str) -> Result<Matrix3<f64>, String> {
    let (u, f) = (axis(up)?, axis(forward)?);
    if u.dot(&f) != 0.0 {
        return Err(format!(
            "up {up} and forward {forward} are not at right angles"
        ));
    }
    // The matrix whose columns are the mesh's left, up and forward maps
    // model coordinates to the mesh's; its transpose maps back.
    let left = u.cross(&f);
    Ok(Matrix3::from_columns(&[left, u, f]).transpose())
}

fn axis(name: &str) -> Result<Vector3<f64>, String> {
    let v = match name {
        "+x" | "x" => Vector3::x(),
        "-x" => -Vector3::x(),
        "+y" | "y" => Vector3::y(),
        "-y" => -Vector3::y(),
        "+z" | "z" => Vector3::z(),
        "-z" => -Vector3::z(),
        _ => {
            return Err(format!(
                "expected one of +x, -x, +y, -y, +z, -z, got {}",
                super::quoted(name)
            ));
        }
    };
    Ok(v)
}

/// A feature's name and position.
type Named = (&'static str, Vector3<f64>);

/// Checks that `features` on `positions` (in the model frame) point up,
/// forward and left along +y, +z and +x; the error says what the features
/// say instead.
pub fn check(features: &[Feature], positions: &[Point3<f64>]) -> Result<(), String> {
    let at = |names: &[&'static str]| -> Option<Named> {
        names.iter().find_map(|n| {
            let f = features.iter().find(|f| f.name == *n)?;
            Some((*n, positions.get(f.vertex as usize)?.coords))
        })
    };
    let between = |(to, from): (Named, Named)| (to.1 - from.1, format!("{} from {}", to.0, from.0));
    let eyes = at(&["eye_r_outer"]).zip(at(&["eye_l_outer"]));
    let up = at(&["head_top", "glabella", "nasion"])
        .zip(at(&["chin", "lip_lower", "subnasale"]))
        .map(between);
    let eyes_mid = eyes.map(|(r, l)| ("the eyes' middle", (r.1 + l.1) / 2.0));
    let forward = at(&["nose_tip"])
        .zip(eyes_mid.or(at(&["head_back"])))
        .map(|pair| {
            // Across the up direction: the nose points down as much as forward.
            let (mut d, how) = between(pair);
            if let Some((u, _)) = &up
                && u.norm() > 0.0
            {
                let u = u.normalize();
                d -= u * d.dot(&u);
            }
            (d, how)
        });
    let left = eyes.map(|(r, l)| between((l, r)));
    let name = |d: &Vector3<f64>| {
        let k = d.iamax();
        (
            k,
            format!(
                "{}{}",
                if d[k] < 0.0 { "-" } else { "+" },
                ["x", "y", "z"][k]
            ),
        )
    };
    let up = up.map(|(d, how)| (name(&d), how));
    let forward = forward.map(|(d, how)| (name(&d), how));
    let wrong = |said: &Option<((usize, String), String)>, want: &str| {
        said.as_ref().is_some_and(|((_, s), _)| s != want)
    };
    if wrong(&up, "+y") || wrong(&forward, "+z") {
        let how: Vec<String> = [&up, &forward]
            .into_iter()
            .zip(["up", "forward"])
            .filter_map(|(s, what)| {
                s.as_ref()
                    .map(|((_, axis), how)| format!("{what} is {axis} ({how})"))
            })
            .collect();
        let (u, f) = (
            up.as_ref().map_or((1, "+y".to_string()), |s| s.0.clone()),
            forward
                .as_ref()
                .map_or((2, "+z".to_string()), |s| s.0.clone()),
        );
        let hint = if u.0 == f.0 {
            "; they do not give the axes clearly: check the features' vertices".to_string()
        } else {
            format!(": add axes = {{ up = \"{}\", forward = \"{}\" }}", u.1, f.1)
        };
        return Err(format!(
            "the features say the mesh's {}, not the model frame's +y up and +z forward{hint}",
            how.join(" and ")
        ));
    }
    if let Some((d, how)) = left
        && name(&d).1 != "+x"
    {
        return Err(format!(
            "the subject's left is {} ({how}), not +x: the mesh is mirrored, or the definition's right and left features are swapped",
            name(&d).1
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{SeenIn, Side};

    fn feature(name: &str, vertex: u32) -> Feature {
        Feature {
            name: name.into(),
            vertex,
            side: Side::Mid,
            seen_in: SeenIn::default(),
        }
    }

    #[test]
    fn a_z_up_mesh_is_named_and_turned() {
        // Blender's frame: z up, -y forward (the face looks along -y).
        let z_up = [
            Point3::new(0.0, 0.0, 10.0),  // head_top
            Point3::new(0.0, 0.0, -10.0), // chin
            Point3::new(0.0, -3.0, 0.0),  // nose_tip
            Point3::new(-4.0, 0.0, 1.0),  // eye_r_outer
            Point3::new(4.0, 0.0, 1.0),   // eye_l_outer
        ];
        let features: Vec<Feature> = ["head_top", "chin", "nose_tip", "eye_r_outer", "eye_l_outer"]
            .iter()
            .zip(0..)
            .map(|(n, v)| feature(n, v))
            .collect();
        let e = check(&features, &z_up).unwrap_err();
        assert!(
            e.contains("add axes = { up = \"+z\", forward = \"-y\" }"),
            "{e}"
        );
        let r = rotation("+z", "-y").unwrap();
        let turned: Vec<Point3<f64>> = z_up.iter().map(|p| Point3::from(r * p.coords)).collect();
        check(&features, &turned).unwrap();
        // Mirrored: the left eye on the right.
        let mirrored: Vec<Point3<f64>> =
            turned.iter().map(|p| Point3::new(-p.x, p.y, p.z)).collect();
        let e = check(&features, &mirrored).unwrap_err();
        assert!(e.contains("the mesh is mirrored"), "{e}");
        assert!(rotation("+y", "+y").is_err() && rotation("up", "+z").is_err());
        // A head pitched 20 degrees nose-down is still +y up and +z forward
        // (its nose points down as much as forward).
        let pitch = nalgebra::Rotation3::from_axis_angle(&Vector3::x_axis(), 20f64.to_radians());
        let shipped_like = [
            Point3::new(0.0, 10.0, 0.0),
            Point3::new(0.0, -10.0, 1.0),
            Point3::new(0.0, -3.0, 4.5),
            Point3::new(-4.0, 0.0, 0.0),
            Point3::new(4.0, 0.0, 0.0),
        ];
        let pitched: Vec<Point3<f64>> = shipped_like.iter().map(|p| pitch * p).collect();
        check(&features, &pitched).unwrap();
    }
}
