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
    let mean =
        |a: (&'static str, Vector3<f64>), b: (&'static str, Vector3<f64>)| (a.0, (a.1 + b.1) / 2.0);
    let eyes = at(&["eye_r_outer"]).zip(at(&["eye_l_outer"]));
    let up = at(&["head_top", "glabella", "nasion"]).zip(at(&["chin", "lip_lower", "subnasale"]));
    let forward = at(&["nose_tip"]).zip(eyes.map(|(r, l)| mean(r, l)).or(at(&["head_back"])));
    let left = eyes.map(|(r, l)| (l, r));
    let says = |(to, from): (Named, Named)| {
        let d = to.1 - from.1;
        let k = d.iamax();
        let name = format!(
            "{}{}",
            if d[k] < 0.0 { "-" } else { "+" },
            ["x", "y", "z"][k]
        );
        (name, format!("{} from {}", to.0, from.0))
    };
    let up = up.map(says);
    let forward = forward.map(says);
    let wrong =
        |said: &Option<(String, String)>, want: &str| said.as_ref().is_some_and(|(s, _)| s != want);
    if wrong(&up, "+y") || wrong(&forward, "+z") {
        let (u, f) = (
            up.clone().map_or("+y".into(), |s| s.0),
            forward.clone().map_or("+z".into(), |s| s.0),
        );
        let how: Vec<String> = [up, forward]
            .into_iter()
            .zip(["up", "forward"])
            .filter_map(|(s, what)| s.map(|(axis, how)| format!("{what} is {axis} ({how})")))
            .collect();
        return Err(format!(
            "the features say the mesh's {}, not the model frame's +y up and +z forward: add axes = {{ up = \"{u}\", forward = \"{f}\" }}",
            how.join(" and ")
        ));
    }
    if let Some((axis, how)) = left.map(says)
        && axis != "+x"
    {
        return Err(format!(
            "the subject's left is {axis} ({how}), not +x: the mesh is mirrored, or the definition's right and left features are swapped"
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
    }
}
