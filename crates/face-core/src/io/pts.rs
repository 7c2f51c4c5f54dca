//! iBUG / 300-W `.pts` landmark files (68 points, 1-based pixel
//! coordinates), mapped to feature names through the vocabulary.
use std::collections::BTreeMap;
use std::path::Path;

use nalgebra::Point2;

use super::IoError;

/// 0-based iBUG-68 index -> feature name, from the vocabulary.
pub fn ibug68_names() -> BTreeMap<usize, String> {
    super::vocabulary::entries()
        .iter()
        .filter_map(|e| Some((e.ibug68?, e.name.clone())))
        .collect()
}

/// Parses a `.pts` file: `version: 1`, `n_points: N`, `{`, N lines `x y`, `}`.
/// Coordinates are 1-based (300-W), so one is subtracted from each.
pub fn parse_pts(text: &str, path: &Path) -> Result<Vec<Point2<f64>>, IoError> {
    let mut n = None;
    let mut points = Vec::new();
    let mut inside = false;
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        let err = |m: &str| IoError::parse(path, i + 1, m.to_string());
        if let Some(rest) = line.strip_prefix("n_points:") {
            n = Some(
                rest.trim()
                    .parse::<usize>()
                    .map_err(|_| err("n_points must be a whole number"))?,
            );
        } else if line == "{" {
            inside = true;
        } else if line == "}" {
            inside = false;
        } else if inside && !line.is_empty() {
            let mut it = line
                .split_whitespace()
                .map(|v| v.parse::<f64>().ok().filter(|v| v.is_finite()));
            match (it.next().flatten(), it.next().flatten(), it.next()) {
                (Some(x), Some(y), None) => points.push(Point2::new(x - 1.0, y - 1.0)),
                _ => return Err(err("expected two finite numbers 'x y'")),
            }
        }
    }
    match n {
        Some(n) if n == points.len() => Ok(points),
        Some(n) => Err(IoError::parse(
            path,
            0,
            format!("n_points says {n} but the file has {}", points.len()),
        )),
        None => Err(IoError::parse(
            path,
            0,
            "no 'n_points:' line: not a .pts file",
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn maps_the_68_points_to_features() {
        let names = ibug68_names();
        assert_eq!(names.get(&30).map(String::as_str), Some("nose_tip"));
        assert_eq!(names.get(&8).map(String::as_str), Some("chin"));
        let mut text = String::from("version: 1\nn_points: 68\n{\n");
        for i in 0..68 {
            text.push_str(&format!("{}.5 {}\n", 100 + i, 200 + i));
        }
        text.push_str("}\n");
        let pts = parse_pts(&text, Path::new("f.pts")).unwrap();
        assert_eq!(pts[30], Point2::new(129.5, 229.0));
        let e = parse_pts("version: 1\nn_points: 3\n{\n1 2\n}\n", Path::new("f.pts"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("n_points says 3"), "{e}");
    }
}
