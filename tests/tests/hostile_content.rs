//! Files that are files but lie: broken glTF containers and buffers,
//! definitions that would panic or allocate without bound, views whose
//! keys are misspelt or whose marks cannot place a head, numbers a camera
//! cannot have, names built to flood a terminal. Each gets exit 2 and one
//! message that names the file and the field, quickly.
#![allow(clippy::unwrap_used, clippy::expect_used)]
use std::time::Instant;

use face_core::io::definition::read_mesh;
use faceadapt_tests::{Scratch, assert_refused, example_views, root, stderr};
use serde_json::{Value, json};

/// A one-triangle glTF JSON with `buffer` as its buffer's uri.
fn gltf(buffer_uri: &str, extra: &str) -> String {
    format!(
        r#"{{"asset":{{"version":"2.0"}},"buffers":[{{"uri":"{buffer_uri}","byteLength":36}}],
"bufferViews":[{{"buffer":0,"byteLength":36}}{extra}],
"accessors":[{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}}],
"meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}}}}]}}]}}"#
    )
}

fn triangle() -> Vec<u8> {
    [0f32, 0., 0., 1., 0., 0., 0., 1., 0.]
        .iter()
        .flat_map(|f| f.to_le_bytes())
        .collect()
}

#[test]
fn broken_gltf_is_an_error_not_a_panic_or_an_abort() {
    let s = Scratch::new("gltf");
    s.write("buf.bin", triangle());
    // The good case reads.
    let good = s.write("good.gltf", gltf("buf.bin", ""));
    assert_eq!(read_mesh(&good).unwrap().positions.len(), 3);
    let refused = |name: &str, bytes: &[u8], want: &str| {
        let p = s.write(name, bytes);
        let t = Instant::now();
        let e = read_mesh(&p).unwrap_err().to_string();
        assert!(
            e.starts_with(&p.display().to_string()) && e.contains(want),
            "{name}: wanted '{want}' in {e}"
        );
        assert!(t.elapsed().as_secs() < 2, "{name}: {:?}", t.elapsed());
    };
    // A 12-byte GLB whose header says 4 bytes (gltf 1.4 allocates 4 GB).
    let mut glb = b"glTF".to_vec();
    glb.extend(2u32.to_le_bytes());
    glb.extend(4u32.to_le_bytes());
    refused(
        "short.glb",
        &glb,
        "the header gives a length of 4 bytes, the file has 12",
    );
    // A chunk longer than the file.
    let mut glb = b"glTF".to_vec();
    glb.extend(2u32.to_le_bytes());
    glb.extend(28u32.to_le_bytes());
    glb.extend(1_000_000u32.to_le_bytes());
    glb.extend(b"JSON{}  ");
    glb.truncate(28);
    glb.resize(28, b' ');
    refused(
        "chunk.glb",
        &glb,
        "claims 1000000 bytes, past the end of the file",
    );
    // A buffer URI with invalid percent-encoding (gltf 1.4 panics).
    refused(
        "percent.gltf",
        gltf("b%zz.bin", "").as_bytes(),
        "buffers[0]: uri 'b%zz.bin': invalid percent-encoding",
    );
    // An absolute buffer path or another scheme.
    refused(
        "abs.gltf",
        gltf("/etc/passwd", "").as_bytes(),
        "only a path relative to the glTF file",
    );
    // The accessor runs past its view.
    let past = gltf("buf.bin", "").replace("\"count\":3", "\"count\":4");
    refused(
        "past.gltf",
        past.as_bytes(),
        "accessors[0] (POSITION): 4 elements of 12 bytes",
    );
    // The view runs past its buffer's data.
    let short = gltf("buf.bin", "")
        .replace("\"byteLength\":36}]", "\"byteLength\":36}] ")
        .replace(
            "{\"buffer\":0,\"byteLength\":36}",
            "{\"buffer\":0,\"byteLength\":360}",
        );
    refused(
        "view.gltf",
        short.as_bytes(),
        "bufferViews[0] (360 bytes at 0) runs past its buffer",
    );
    // Positions of the wrong type.
    let vec2 = gltf("buf.bin", "").replace("\"VEC3\"", "\"VEC2\"");
    refused(
        "vec2.gltf",
        vec2.as_bytes(),
        "accessors[0] (POSITION): Vec2 F32 is not a type glTF allows here",
    );
    // An unused image whose view runs past its buffer is not read at all
    // (gltf 1.4's importer panics on it).
    let image = gltf(
        "buf.bin",
        r#",{"buffer":0,"byteOffset":30,"byteLength":900}"#,
    )
    .replace(
        "\"meshes\"",
        "\"images\":[{\"bufferView\":1,\"mimeType\":\"image/png\"}],\"meshes\"",
    );
    let p = s.write("image.gltf", image);
    assert_eq!(read_mesh(&p).unwrap().triangles.len(), 1);
}

/// A copy of the shipped head in `s` with its definition text changed by
/// `edit`, and the example views; returns the run's output.
fn adapt_with_definition(s: &Scratch, edit: impl Fn(String) -> String) -> std::process::Output {
    let head = root().join("assets/ict-head");
    for f in ["head.obj", "identity.modes", "expressions.modes"] {
        std::fs::copy(head.join(f), s.join(f)).unwrap();
    }
    let def = std::fs::read_to_string(head.join("head.toml")).unwrap();
    s.write("head.toml", edit(def));
    let views = example_views();
    s.run(&[
        "adapt",
        "--views",
        views.to_str().unwrap(),
        "--model",
        "head.toml",
        "--out",
        "head.glb",
    ])
}

#[test]
fn definitions_that_would_panic_or_allocate_without_bound() {
    type Edit<'a> = &'a dyn Fn(String) -> String;
    let cases: &[(&str, Edit, &str)] = &[
        (
            "thrice",
            &|d| {
                d.replacen(
                    "features = [\"chin\", \"jaw_r_mid\", \"jaw_l_mid\"]",
                    "features = [\"chin\", \"chin\", \"chin\", \"jaw_r_mid\", \"jaw_l_mid\"]",
                    1,
                )
            },
            "head.toml: part 'jaw' lists feature 'chin' more than once",
        ),
        (
            "range",
            &|d| {
                d + "\n[[parts]]\nname = \"huge\"\nfeatures = [\"a\"]\nvertices = [[0, 4294967295]]\n"
            },
            "head.toml: parts[9] 'huge'.vertices: vertex 4294967295 is out of range (the mesh has",
        ),
        (
            "overlapping",
            &|d| {
                d + &format!(
                    "\n[[parts]]\nname = \"many\"\nfeatures = [\"a\"]\nvertices = [{}]\n",
                    vec!["[0, 10000]"; 40].join(", ")
                )
            },
            "lists more vertices than the mesh's",
        ),
        (
            "tipp",
            &|d| d.replace("nose_tip", "nose_tipp"),
            "features.nose_tipp: not a feature of the vocabulary (assets/vocabulary.toml); did you mean 'nose_tip'?",
        ),
        (
            "side",
            &|d| {
                d.lines()
                    .map(|l| match l.starts_with("eye_r_outer ") {
                        true => l.replace("side = \"r\"", "side = \"l\""),
                        false => l.to_string(),
                    })
                    .collect::<Vec<_>>()
                    .join("\n")
            },
            "features.eye_r_outer.side: is 'l', but eye_r_outer is on side \"r\"",
        ),
    ];
    for (name, edit, want) in cases {
        let s = Scratch::new(&format!("def-{name}"));
        let t = Instant::now();
        let o = adapt_with_definition(&s, edit);
        assert_refused(&o, want);
        assert!(t.elapsed().as_secs() < 10, "{name}: {:?}", t.elapsed());
        assert!(!s.join("head.glb").exists());
    }
}

#[test]
fn a_huge_vertex_is_refused_before_it_becomes_inf_in_the_glb() {
    let s = Scratch::new("huge-vertex");
    let head = root().join("assets/ict-head");
    let obj = std::fs::read_to_string(head.join("head.obj")).unwrap();
    let i = obj.find("\nv ").unwrap() + 1;
    let j = i + obj[i..].find('\n').unwrap();
    s.write("head.obj", format!("{}v 1e300 0 0{}", &obj[..i], &obj[j..]));
    for f in ["identity.modes", "expressions.modes", "head.toml"] {
        std::fs::copy(head.join(f), s.join(f)).unwrap();
    }
    let views = example_views();
    let o = s.run(&[
        "adapt",
        "--views",
        views.to_str().unwrap(),
        "--model",
        "head.toml",
        "--out",
        "head.glb",
    ]);
    assert_refused(
        &o,
        "head.toml: vertex 0 has the coordinate 1e300; a coordinate must be finite and within +-1e6",
    );
}

fn views_json() -> Value {
    serde_json::from_str(&std::fs::read_to_string(example_views()).unwrap()).unwrap()
}

/// Adapts views `v` (written beside copies of the example photos).
fn adapt_views(s: &Scratch, v: &Value) -> std::process::Output {
    s.write("views.json", serde_json::to_string_pretty(v).unwrap());
    s.run(&["adapt", "--views", "views.json", "--out", "head.glb"])
}

#[test]
fn misspelt_keys_are_refused_not_ignored() {
    for (name, path, key, value, want) in [
        (
            "side",
            "profile",
            "Side",
            json!("left"),
            "unknown field `Side`",
        ),
        (
            "unit",
            "camera",
            "unit",
            json!("mm"),
            "unknown field `unit`",
        ),
        ("top", "", "fromat", json!("x"), "unknown field `fromat`"),
    ] {
        let s = Scratch::new(&format!("key-{name}"));
        let mut v = views_json();
        let at = if path.is_empty() {
            &mut v
        } else {
            &mut v[path]
        };
        at[key] = value;
        let o = adapt_views(&s, &v);
        assert_refused(&o, want);
        assert!(stderr(&o).contains("views.json:"), "{}", stderr(&o));
    }
}

#[test]
fn marks_that_cannot_place_a_head() {
    type Edit<'a> = &'a dyn Fn(usize, &mut Vec<f64>);
    let edits: [(&str, Edit, &str); 3] = [
        (
            "one-line",
            &|i, p| *p = vec![1000.0 + 10.0 * i as f64, 1500.0 + 20.0 * i as f64],
            "lie nearly on one line",
        ),
        (
            "one-point",
            &|i, p| *p = vec![1000.0 + 1e-10 * i as f64, 1500.0],
            "front view: the marks lie within 0.000 px",
        ),
        (
            "origin",
            &|_, p| *p = vec![0.0, 0.0],
            "front view: the marks lie within 0.000 px",
        ),
    ];
    for (name, edit, want) in edits {
        let s = Scratch::new(&format!("marks-{name}"));
        let mut v = views_json();
        // One number per feature, the same in both photos.
        let names: Vec<String> = v["front"]["points"]
            .as_object()
            .unwrap()
            .keys()
            .cloned()
            .collect();
        for view in ["front", "profile"] {
            let points = v[view]["points"].as_object_mut().unwrap();
            for (feature, p) in points.iter_mut() {
                let i = names
                    .iter()
                    .position(|n| n == feature)
                    .unwrap_or(names.len());
                let mut xy: Vec<f64> = p
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|c| c.as_f64().unwrap())
                    .collect();
                edit(i, &mut xy);
                *p = json!(xy);
            }
        }
        let o = adapt_views(&s, &v);
        assert_refused(&o, want);
        assert!(!s.join("head.glb").exists(), "{name}");
    }
}

#[test]
fn numbers_no_camera_has_are_blamed_on_the_camera() {
    for (name, focal, want) in [
        (
            "huge",
            json!(1e308),
            "camera.focal_px: 1e308 is not between 1e0 and 1e6",
        ),
        (
            "tiny",
            json!(1e-30),
            "camera.focal_px: 1e-30 is not between 1e0 and 1e6",
        ),
    ] {
        let s = Scratch::new(&format!("focal-{name}"));
        let mut v = views_json();
        v["camera"]["focal_px"] = focal;
        assert_refused(&adapt_views(&s, &v), want);
    }
}

#[test]
fn a_pts_point_far_outside_the_image_is_refused_like_a_point() {
    let s = Scratch::new("pts-outside");
    let mut pts = String::from("version: 1\nn_points: 68\n{\n");
    for i in 0..68 {
        let x = if i == 30 { 99999.0 } else { 900.0 + i as f64 };
        pts.push_str(&format!("{x} {}\n", 1400 + i));
    }
    pts.push_str("}\n");
    s.write("front.pts", pts);
    let mut v = views_json();
    v["front"]["points"] = json!({});
    v["front"]["pts"] = json!("front.pts");
    let o = adapt_views(&s, &v);
    assert_refused(&o, "front.pts (");
    assert!(
        stderr(&o).contains("point 31): [99998, 1429] is far outside the 2000 x 3000 image"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn names_built_to_flood_or_drive_a_terminal_are_shown_short_and_escaped() {
    let s = Scratch::new("flood");
    let mut v = views_json();
    let name = format!("\u{1b}]0;owned\u{7}{}", "x".repeat(10 << 20));
    v["front"]["points"][name.as_str()] = json!([1000.0, 1500.0]);
    let o = adapt_views(&s, &v);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{}", &e[..e.len().min(500)]);
    assert!(e.len() < 400, "{} bytes of message", e.len());
    assert!(!e.contains('\u{1b}') && !e.contains('\u{7}'), "{e}");
    assert!(
        e.contains("\\u{1b}]0;owned\\u{7}xxx") && e.contains("more characters"),
        "{e}"
    );
}

#[test]
fn keys_and_words_from_a_file_are_shown_escaped_and_short_too() {
    let s = Scratch::new("flood-key");
    let flood = format!("\u{1b}]0;owned\u{7}{}", "y".repeat(1 << 20));
    for (name, edit) in [
        (
            "key",
            &(|v: &mut Value, f: &str| v["camera"][f] = json!(1)) as &dyn Fn(&mut Value, &str),
        ),
        ("format", &|v: &mut Value, f: &str| v["format"] = json!(f)),
        ("model", &|v: &mut Value, f: &str| {
            v["camera"]["model"] = json!(f)
        }),
        ("image", &|v: &mut Value, f: &str| {
            v["camera"] = json!({"model": "estimate"});
            v["front"]["image"] = json!(f);
            v["front"]["pts"] = json!(f);
        }),
    ] {
        let mut v = views_json();
        edit(&mut v, &flood);
        let o = adapt_views(&s, &v);
        let e = stderr(&o);
        assert_eq!(
            o.status.code(),
            Some(2),
            "{name}: {}",
            &e[..e.len().min(300)]
        );
        assert!(e.len() < 2500, "{name}: {} bytes of message", e.len());
        assert!(!e.contains('\u{1b}') && !e.contains('\u{7}'), "{name}: {e}");
    }
}

#[test]
fn a_key_of_another_camera_is_refused_not_ignored() {
    let s = Scratch::new("other-camera");
    let mut v = views_json();
    v["camera"]["model"] = json!("estimate");
    let o = adapt_views(&s, &v);
    assert_refused(
        &o,
        "camera.focal_px: is not a key of the 'estimate' camera (a focal length guess goes in camera.front.focal_px",
    );
}

#[test]
fn sparse_accessors_and_meshes_beyond_the_limits_are_refused_while_read() {
    let s = Scratch::new("sparse");
    s.write("buf.bin", triangle());
    let sparse = gltf("buf.bin", "").replace(
        "\"count\":3,",
        "\"count\":3,\"sparse\":{\"count\":1,\"indices\":{\"bufferView\":0,\"componentType\":5125},\"values\":{\"bufferView\":0}},",
    );
    let p = s.write("sparse.gltf", sparse);
    let e = read_mesh(&p).unwrap_err().to_string();
    assert!(
        e.contains("accessors[0] (POSITION): sparse accessors are not read"),
        "{e}"
    );
    let many = s.write(
        "many.obj",
        "v 0 0 0\n".repeat(face_core::model::MAX_VERTICES + 1),
    );
    let t = Instant::now();
    let e = read_mesh(&many).unwrap_err().to_string();
    assert!(e.contains(":1500001: more than 1500000 vertices"), "{e}");
    assert!(t.elapsed().as_secs() < 5);
    let claims = gltf("buf.bin", "").replace("\"count\":3", "\"count\":2000000");
    let e = read_mesh(&s.write("claims.gltf", claims))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("2000000 elements; a model may have at most 1500000 vertices"),
        "{e}"
    );
}

#[test]
fn a_byte_order_mark_is_no_error() {
    let s = Scratch::new("bom");
    let text = std::fs::read_to_string(example_views()).unwrap();
    s.write("views.json", format!("\u{feff}{text}"));
    for f in ["front.jpg", "profile.jpg"] {
        std::fs::copy(example_views().with_file_name(f), s.join(f)).unwrap();
    }
    let o = s.run(&["adapt", "--views", "views.json", "--out", "head.glb"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
}

#[test]
fn marks_of_features_the_model_lacks_are_dropped_with_a_warning() {
    let s = Scratch::new("face-only");
    // A model without the skull's features: a face-only definition.
    let o = adapt_with_definition(&s, |d| {
        let a = d.find("[[parts]]\nname = \"cranium\"").unwrap();
        let d = d[..a].to_string();
        d.lines()
            .filter(|l| !l.starts_with("head_top") && !l.starts_with("head_back"))
            .map(|l| format!("{l}\n"))
            .collect()
    });
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(0), "{e}");
    assert!(
        e.contains("warning: ")
            && e.contains(
                "front.points.head_top: the model has no such feature; the mark is ignored"
            ),
        "{e}"
    );
    assert!(s.join("head.glb").is_file());
}

/// The example views with every right and left name swapped.
fn swapped(text: &str) -> String {
    text.replace("_r_", "_R_")
        .replace("_l_", "_r_")
        .replace("_R_", "_l_")
        .replace("_r\"", "_R\"")
        .replace("_l\"", "_r\"")
        .replace("_R\"", "_l\"")
}

#[test]
fn marks_with_right_and_left_swapped_are_named() {
    let s = Scratch::new("mirrored");
    for f in ["front.jpg", "profile.jpg"] {
        std::fs::copy(example_views().with_file_name(f), s.join(f)).unwrap();
    }
    let text = std::fs::read_to_string(example_views()).unwrap();
    s.write("views.json", &text);
    let o = s.run(&["adapt", "--views", "views.json", "--out", "head.glb"]);
    assert!(!stderr(&o).contains("mirror image"), "{}", stderr(&o));
    s.write("views.json", swapped(&text));
    let o = s.run(&["adapt", "--views", "views.json", "--out", "head.glb"]);
    let e = stderr(&o);
    eprintln!("{e}");
    assert!(
        e.contains("warning: the points fit the head's mirror image far better than the head"),
        "{e}"
    );
}

/// The shipped head's OBJ with each vertex turned by `turn`.
fn turned_obj(turn: impl Fn([f64; 3]) -> [f64; 3]) -> String {
    let obj = std::fs::read_to_string(root().join("assets/ict-head/head.obj")).unwrap();
    obj.lines()
        .map(|l| match l.strip_prefix("v ") {
            Some(rest) => {
                let c: Vec<f64> = rest
                    .split_whitespace()
                    .map(|v| v.parse().unwrap())
                    .collect();
                let [x, y, z] = turn([c[0], c[1], c[2]]);
                format!("v {x} {y} {z}\n")
            }
            None => format!("{l}\n"),
        })
        .collect()
}

#[test]
fn a_z_up_mesh_says_which_axes_to_declare_and_then_adapts_the_same() {
    let s = Scratch::new("z-up");
    let def = std::fs::read_to_string(root().join("assets/ict-head/head.toml")).unwrap();
    // Modes and expressions are offsets in the model frame: a turned mesh
    // has neither.
    let no_modes =
        faceadapt_tests::without_expressions(&def.replacen("modes = \"identity.modes\"", "", 1));
    let views = example_views();
    let adapt = |out: &str| {
        s.run(&[
            "adapt",
            "--views",
            views.to_str().unwrap(),
            "--model",
            "head.toml",
            "--out",
            out,
            "--stage",
            "rigid",
        ])
    };
    // The reference: the model frame's mesh.
    s.write("head.obj", turned_obj(|p| p));
    s.write("head.toml", &no_modes);
    assert_eq!(adapt("reference.glb").status.code(), Some(0));
    // Blender's frame: z up, the face looking along -y.
    s.write("head.obj", turned_obj(|[x, y, z]| [x, -z, y]));
    assert_refused(
        &adapt("head.glb"),
        "head.toml: features: the features say the mesh's up is +z",
    );
    assert_refused(
        &adapt("head.glb"),
        "add axes = { up = \"+z\", forward = \"-y\" }",
    );
    s.write(
        "head.toml",
        no_modes.replacen(
            "units = \"cm\"",
            "units = \"cm\"\naxes = { up = \"+z\", forward = \"-y\" }",
            1,
        ),
    );
    let o = adapt("head.glb");
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let a = read_mesh(&s.join("head.glb")).unwrap().positions;
    let b = read_mesh(&s.join("reference.glb")).unwrap().positions;
    let worst = a
        .iter()
        .zip(&b)
        .map(|(p, q)| (p - q).norm())
        .fold(0.0, f64::max);
    assert!(worst < 1e-6, "{worst} m");
    // A mirrored mesh.
    s.write("head.obj", turned_obj(|[x, y, z]| [-x, y, z]));
    s.write("head.toml", &no_modes);
    assert_refused(
        &adapt("head.glb"),
        "the mesh is mirrored, or the definition's right and left features are swapped",
    );
}

#[test]
fn a_mesh_in_the_wrong_unit_is_named() {
    let s = Scratch::new("units");
    let o = adapt_with_definition(&s, |d| d.replacen("units = \"cm\"", "units = \"m\"", 1));
    let e = stderr(&o);
    assert!(
        e.contains(
            "warning: the outer eye corners are 8.918 m apart, 99.088 times a person's 9 cm"
        ) && e.contains("is the mesh in cm (units = \"cm\")?"),
        "{e}"
    );
}

#[test]
fn a_point_of_four_numbers_or_a_mesh_as_the_model_says_what_is_expected() {
    let s = Scratch::new("expected");
    let mut v = views_json();
    v["front"]["points"]["chin"] = json!([1.0, 2.0, 3.0, 4.0]);
    assert_refused(
        &adapt_views(&s, &v),
        "point 'chin': expected [x, y] or [x, y, sd_px] in pixels, got 4 numbers",
    );
    v["front"]["points"]["chin"] = json!([1.0, 2.0, 0.0]);
    assert_refused(
        &adapt_views(&s, &v),
        "point 'chin': sd_px must be a positive number of pixels, got 0",
    );
    let mesh = root().join("assets/ict-head/head.obj");
    let views = example_views();
    let o = s.run(&[
        "adapt",
        "--views",
        views.to_str().unwrap(),
        "--model",
        mesh.to_str().unwrap(),
        "--out",
        "h.glb",
    ]);
    assert_refused(
        &o,
        "head.obj: is a mesh: a model is a face-model/1 definition (TOML)",
    );
}
