//! The CLI through the built binary: the example person, bad input as a new
//! user would give it, exit codes and atomic output.
// Test code: a failed unwrap is a failed test.
#![allow(clippy::unwrap_used, clippy::expect_used)]
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_face-cli");

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn example() -> PathBuf {
    root().join("assets/examples/person-1/views.json")
}

/// A fresh scratch directory for one test.
fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("face-cli-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run(args: &[&str]) -> Output {
    Command::new(BIN)
        .args(args)
        .output()
        .expect("the binary runs")
}

/// `face-cli adapt` of a views file to a mesh and a report.
fn adapt_to(views: &Path, out: &Path, report: &Path) -> Output {
    run(&[
        "adapt",
        "--views",
        views.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
    ])
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn example_text() -> String {
    std::fs::read_to_string(example()).unwrap()
}

/// Runs `adapt` on a views file with `text` and expects exit 2 with `want` in stderr.
/// The example's text with the x of `feature`'s front point written as `x`.
fn with_front_x(feature: &str, x: &str) -> String {
    let text = example_text();
    let i = text.find(&format!("\"{feature}\"")).unwrap();
    let j = i + text[i..].find('[').unwrap();
    let k = j + text[j..].find(',').unwrap();
    format!("{}[{x}{}", &text[..j], &text[k..])
}

fn expect_bad_views(name: &str, text: &str, want: &str) {
    let d = scratch(name);
    let views = d.join("views.json");
    std::fs::write(&views, text).unwrap();
    let out = d.join("head.glb");
    let o = run(&[
        "adapt",
        "--views",
        views.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{name}: {e}");
    assert!(e.contains(want), "{name}: wanted '{want}' in: {e}");
    assert!(!e.contains("panicked"), "{name}: {e}");
    assert_eq!(e.matches("error:").count(), 1, "{name}: printed once: {e}");
    assert!(!out.exists(), "{name}: no output on failure");
}

#[test]
fn the_example_person_becomes_a_valid_metric_glb() {
    let d = scratch("example");
    let glb = d.join("head.glb");
    let report = d.join("report.json");
    let o = run(&[
        "adapt",
        "--views",
        example().to_str().unwrap(),
        "--out",
        glb.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (doc, buffers, _) = gltf::import(&glb).expect("a valid glTF");
    let prim = doc.meshes().next().unwrap().primitives().next().unwrap();
    let reader = prim.reader(|b| Some(&buffers[b.index()]));
    let ys: Vec<f32> = reader.read_positions().unwrap().map(|p| p[1]).collect();
    let height =
        ys.iter().cloned().fold(f32::MIN, f32::max) - ys.iter().cloned().fold(f32::MAX, f32::min);
    // A head and neck, in metres, upright: 20 to 40 cm tall (the example
    // person's true head and neck is 37.5 cm; the generic one 33.5 cm).
    assert!((0.20..0.40).contains(&height), "height {height} m");
    let nose = reader.read_positions().unwrap().nth(4857).unwrap();
    let back = reader
        .read_positions()
        .unwrap()
        .map(|p| p[2])
        .fold(f32::MAX, f32::min);
    assert!(
        nose[2] > back + 0.15,
        "facing +z: nose {nose:?}, back {back}"
    );
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert_eq!(r["format"], "face-report/1");
    assert_eq!(r["points"].as_array().unwrap().len(), 33);
    assert!(r["rigid"]["rms"].as_f64().unwrap() < 0.6, "rigid rms in cm");
    let mirrored = r["points"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|p| p["rule"] == "mirrored")
        .count();
    assert_eq!(mirrored, 12, "the far-side points are placed by symmetry");
    let points = r["points"].as_array().unwrap();
    let mean = |key: &str| {
        points.iter().map(|p| p[key].as_f64().unwrap()).sum::<f64>() / points.len() as f64
    };
    assert!(
        mean("final_distance") < 0.5 * mean("rigid_distance"),
        "the parts halve the node distances: {} vs {}",
        mean("final_distance"),
        mean("rigid_distance")
    );
    let worst_final = points
        .iter()
        .map(|p| p["final_distance"].as_f64().unwrap())
        .fold(0.0, f64::max);
    assert!(
        worst_final < 0.8,
        "every node within 8 mm of its point: {worst_final}"
    );
    assert!(
        r["parts"]
            .as_array()
            .unwrap()
            .iter()
            .all(|p| p["status"] == "fitted")
    );
}

#[test]
fn obj_output_is_in_the_views_units_and_says_so() {
    let d = scratch("obj");
    let obj = d.join("head.obj");
    let o = run(&[
        "adapt",
        "--views",
        example().to_str().unwrap(),
        "--out",
        obj.to_str().unwrap(),
        "--frame",
        "world",
        "--stage",
        "rigid",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&obj).unwrap();
    assert!(text.contains("# units: cm"));
    assert!(text.contains("mtllib head.mtl") && d.join("head.mtl").exists());
    // World frame: the head sits about a baseline (100 cm) in front of both cameras.
    let first: Vec<f64> = text
        .lines()
        .find(|l| l.starts_with("v "))
        .unwrap()
        .split_whitespace()
        .skip(1)
        .map(|v| v.parse().unwrap())
        .collect();
    assert!(
        (first[0] - 100.0).abs() < 15.0 && (first[2] - 100.0).abs() < 20.0,
        "{first:?}"
    );
    assert_eq!(text.lines().filter(|l| l.starts_with("v ")).count(), 11248);
}

#[test]
fn help_and_version() {
    let o = run(&["adapt", "--help"]);
    assert!(o.status.success());
    assert!(String::from_utf8_lossy(&o.stdout).contains("Examples:"));
    let o = run(&["--version"]);
    assert!(String::from_utf8_lossy(&o.stdout).contains(env!("CARGO_PKG_VERSION")));
    let o = run(&["adapt"]);
    assert_eq!(o.status.code(), Some(2), "usage error");
}

#[test]
fn malformed_json() {
    expect_bad_views("malformed", "{ \"format\": ", "views.json:");
}

#[test]
fn wrong_format() {
    expect_bad_views(
        "format",
        &example_text().replace("face-views/1", "face-views/7"),
        "format: expected \"face-views/1\"",
    );
}

#[test]
fn unknown_feature() {
    expect_bad_views(
        "unknown",
        &example_text().replacen("\"nose_tip\"", "\"nose_tipp\"", 1),
        "front.points.nose_tipp: not a feature of the vocabulary (assets/vocabulary.toml); did you mean 'nose_tip'?",
    );
}

#[test]
fn nan_coordinates() {
    expect_bad_views("nan", &with_front_x("nose_tip", "NaN"), "views.json:");
}

#[test]
fn points_far_outside_the_image() {
    expect_bad_views(
        "outside",
        &with_front_x("chin", "99999.0"),
        "front.points.chin",
    );
}

#[test]
fn a_feature_given_twice() {
    let text = example_text();
    let bad = text.replacen(
        "\"points\": {",
        "\"points\": {\n      \"chin\": [1000.0, 1700.0],",
        1,
    );
    expect_bad_views("twice", &bad, "'chin' is given twice");
}

#[test]
fn too_few_points() {
    let v: serde_json::Value = serde_json::from_str(&example_text()).unwrap();
    let mut v = v;
    let keep = ["nose_tip", "chin"];
    for view in ["front", "profile"] {
        let points = v[view]["points"].as_object_mut().unwrap();
        points.retain(|k, _| keep.contains(&k.as_str()));
    }
    expect_bad_views(
        "few",
        &v.to_string(),
        "only 2 features are marked in both views",
    );
}

#[test]
fn a_point_behind_the_camera() {
    // The profile sees the chin at a column that puts it behind the frontal camera.
    // The frontal ray of the chin and its profile ray meet at (-20, 0, 100),
    // behind the profile camera at (0, 0, 100), which looks along +x.
    let mut v: serde_json::Value = serde_json::from_str(&example_text()).unwrap();
    v["front"]["size_px"] = serde_json::Value::Null;
    v["front"]["points"]["chin"] = serde_json::json!([1000.0 - 2400.0 * 1.2, 1500.0]);
    v["profile"]["points"]["chin"] = serde_json::json!([1000.0, 1500.0]);
    expect_bad_views(
        "behind",
        &v.to_string(),
        "feature 'chin': the point lies behind the profile camera",
    );
}

#[test]
fn missing_output_directory() {
    let o = run(&[
        "adapt",
        "--views",
        example().to_str().unwrap(),
        "--out",
        "/nonexistent-dir/head.glb",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("does not exist"), "{}", stderr(&o));
}

#[test]
fn an_unknown_output_extension() {
    let o = run(&[
        "adapt",
        "--views",
        example().to_str().unwrap(),
        "--out",
        "head.json",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("must end in .glb or .obj"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn a_failed_run_keeps_the_good_file() {
    let d = scratch("keep");
    let glb = d.join("head.glb");
    std::fs::write(&glb, b"good").unwrap();
    let views = d.join("views.json");
    std::fs::write(&views, "{}").unwrap();
    let o = run(&[
        "adapt",
        "--views",
        views.to_str().unwrap(),
        "--out",
        glb.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(std::fs::read(&glb).unwrap(), b"good");
    assert_eq!(
        std::fs::read_dir(&d).unwrap().count(),
        2,
        "no temporary file left"
    );
}

/// Writes a model definition beside `files` and expects exit 2 naming `want`.
fn expect_bad_model(name: &str, toml: &str, files: &[(&str, &[u8])], want: &str) {
    let d = scratch(name);
    for (file, bytes) in files {
        std::fs::write(d.join(file), bytes).unwrap();
    }
    let model = d.join("model.toml");
    std::fs::write(&model, toml).unwrap();
    let out = d.join("head.glb");
    let o = run(&[
        "adapt",
        "--views",
        example().to_str().unwrap(),
        "--model",
        model.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{name}: {e}");
    assert!(e.contains(want), "{name}: wanted '{want}' in: {e}");
    assert!(!e.contains("panicked"));
    assert!(!out.exists());
}

const TETRA: &str = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";

#[test]
fn malformed_toml() {
    expect_bad_model(
        "toml",
        "format = \"face-model/1\"\nmesh = ",
        &[],
        "model.toml:",
    );
}

#[test]
fn truncated_mesh() {
    let obj = std::fs::read(root().join("assets/ict-head/head.obj")).unwrap();
    let cut = &obj[..obj.len() / 3];
    let toml = "format = \"face-model/1\"\nmesh = \"head.obj\"\n";
    expect_bad_model("truncated", toml, &[("head.obj", cut)], "head.obj");
}

#[test]
fn not_a_mesh() {
    let toml = "format = \"face-model/1\"\nmesh = \"head.obj\"\n";
    expect_bad_model(
        "notmesh",
        toml,
        &[("head.obj", b"hello, I am a text file\n")],
        "not a mesh",
    );
}

#[test]
fn vertex_index_out_of_range() {
    let toml = "format = \"face-model/1\"\nmesh = \"m.obj\"\n[features]\nnose_tip = { vertex = 40, side = \"mid\" }\n";
    expect_bad_model(
        "range",
        toml,
        &[("m.obj", TETRA.as_bytes())],
        "vertex 40 is out of range",
    );
}

#[test]
fn unknown_feature_in_a_part() {
    let toml = "format = \"face-model/1\"\nmesh = \"m.obj\"\n[features]\nnose_tip = { vertex = 0, side = \"mid\" }\n\n[[parts]]\nname = \"nose\"\nfeatures = [\"nose_tip\", \"nasion\", \"chin\"]\nvertices = [[0, 3]]\n";
    expect_bad_model(
        "partfeature",
        toml,
        &[("m.obj", TETRA.as_bytes())],
        "part 'nose': unknown feature 'nasion'",
    );
}

#[test]
fn a_part_without_enough_points_stays_rigid() {
    let d = scratch("rigidpart");
    let mut v: serde_json::Value = serde_json::from_str(&example_text()).unwrap();
    for view in ["front", "profile"] {
        let points = v[view]["points"].as_object_mut().unwrap();
        points.retain(|k, _| !k.starts_with("brow_r"));
    }
    let views = d.join("views.json");
    std::fs::write(&views, v.to_string()).unwrap();
    let report = d.join("r.json");
    let o = run(&[
        "adapt",
        "--views",
        views.to_str().unwrap(),
        "--out",
        d.join("h.glb").to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("warning: part 'brow_r' stays rigid"),
        "{}",
        stderr(&o)
    );
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    let brow = r["parts"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"] == "brow_r")
        .unwrap()
        .clone();
    assert_eq!(brow["status"], "rigid");
}

#[test]
fn batch_keeps_going_and_summarises() {
    let d = scratch("batch");
    std::fs::write(d.join("bad.json"), "{ nope").unwrap();
    let manifest = d.join("people.jsonl");
    let good = example();
    std::fs::write(&manifest, format!("{:?}\n{{\"views\": \"bad.json\", \"name\": \"broken\"}}\n{{\"views\": {:?}, \"name\": \"again\"}}\n", good, good)).unwrap();
    let out = d.join("out");
    std::fs::create_dir_all(&out).unwrap();
    let o = run(&[
        "adapt",
        "--batch",
        manifest.to_str().unwrap(),
        "--out-dir",
        out.to_str().unwrap(),
    ]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(
        e.contains("2 of 3 adapted") && e.contains("line 2") && e.contains("1 of 3 cases failed"),
        "{e}"
    );
    assert!(
        out.join("person-1.glb").exists()
            && out.join("again.glb").exists()
            && !out.join("broken.glb").exists()
    );
}

#[test]
fn a_modes_file_that_fits_nothing_is_refused_naming_it() {
    let toml = "format = \"face-model/1\"\nmesh = \"m.obj\"\nmodes = \"bad.modes\"\n\
        [features]\nnose_tip = { vertex = 3, side = \"mid\" }\nchin = { vertex = 0, side = \"mid\" }\n\
        nasion = { vertex = 2, side = \"mid\" }\n";
    let mesh: (&str, &[u8]) = ("m.obj", TETRA.as_bytes());
    // Neither face-modes/1 nor whole f32 modes of 4 vertices (48 bytes each).
    let bad: (&str, &[u8]) = ("bad.modes", &[1u8; 50]);
    expect_bad_model("badmodes", toml, &[mesh, bad], "bad.modes: modes:");
    expect_bad_model("nomodes", toml, &[mesh], "bad.modes");
}

/// The shipped head's definition and mesh in `d`, its modes line replaced by `modes`.
fn shipped_head_in(d: &Path, modes: &str) -> PathBuf {
    let head = root().join("assets/ict-head");
    for f in ["head.obj", "expressions.modes"] {
        std::fs::copy(head.join(f), d.join(f)).unwrap();
    }
    let toml = std::fs::read_to_string(head.join("head.toml")).unwrap();
    let toml = toml.replace("modes = \"identity.modes\"", modes);
    let path = d.join("head.toml");
    std::fs::write(&path, toml).unwrap();
    path
}

fn report_of(args: &[&str], report: &Path) -> serde_json::Value {
    let o = run(args);
    assert!(o.status.success(), "{}", stderr(&o));
    serde_json::from_str(&std::fs::read_to_string(report).unwrap()).unwrap()
}

#[test]
fn a_model_with_fewer_than_three_features_is_refused() {
    let toml = "format = \"face-model/1\"\nmesh = \"m.obj\"\n";
    let mesh: (&str, &[u8]) = ("m.obj", TETRA.as_bytes());
    expect_bad_model("nofeatures", toml, &[mesh], "defines 0 feature nodes");
}

#[test]
fn a_users_head_brings_its_own_prior_and_the_stages_differ() {
    let d = scratch("ownprior");
    // Three modes of smooth offsets, raw f32 [mode][vertex][xyz] as numpy writes them.
    let mut raw = Vec::new();
    for k in 0..3 {
        for v in 0..11248 {
            for c in 0..3 {
                let x = (((v * 7 + c * 13 + k * 31) % 100) as f32 / 100.0 - 0.5) * 0.2;
                raw.extend_from_slice(&x.to_le_bytes());
            }
        }
    }
    std::fs::write(d.join("mine.f32"), raw).unwrap();
    let model = shipped_head_in(&d, "modes = \"mine.f32\"");
    let report = d.join("r.json");
    let adapt = |model: &Path, stage: &str, out: &str| {
        let out = d.join(out);
        report_of(
            &[
                "adapt",
                "--views",
                example().to_str().unwrap(),
                "--model",
                model.to_str().unwrap(),
                "--stage",
                stage,
                "--out",
                out.to_str().unwrap(),
                "--report",
                report.to_str().unwrap(),
            ],
            &report,
        )
    };
    let mut reports = Vec::new();
    for stage in ["rigid", "prior", "full"] {
        let r = adapt(&model, stage, &format!("{stage}.glb"));
        assert_eq!(r["stage"], stage);
        reports.push(r);
    }
    assert!(
        reports[0].get("prior").is_none(),
        "the rigid stage runs no prior"
    );
    for r in &reports[1..] {
        assert_eq!(r["prior"]["modes"], 3);
        assert_eq!(r["prior"]["weights"].as_array().unwrap().len(), 3);
        assert!(r["points"][0]["robust_weight"].as_f64().is_some());
    }
    let glb = |s: &str| std::fs::read(d.join(format!("{s}.glb"))).unwrap();
    assert_ne!(glb("rigid"), glb("prior"));
    assert_ne!(glb("prior"), glb("full"));

    // The same head without its modes: the prior stage is the rigid one.
    let plain = shipped_head_in(&d, "");
    let r = adapt(&plain, "prior", "plain.glb");
    assert!(r.get("prior").is_none());
    assert_eq!(std::fs::read(d.join("plain.glb")).unwrap(), glb("rigid"));
}

fn phone_example() -> PathBuf {
    root().join("assets/examples/phone-1/views.json")
}

#[test]
fn phone_photos_with_no_numbers_give_a_head_and_their_cameras() {
    let d = scratch("phone");
    let (out, report, resolved) = (
        d.join("head.glb"),
        d.join("report.json"),
        d.join("cameras.json"),
    );
    let o = run(&[
        "adapt",
        "--views",
        phone_example().to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
        "--resolved-views",
        resolved.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(err.contains("EXIF FocalLengthIn35mmFilm 26 mm"), "{err}");
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    let cameras = &r["cameras"];
    assert_eq!(cameras["model"], "estimate");
    assert_eq!(cameras["size_from"], "known-length");
    // The example's photos: lenses of 26 and 52 mm on 3024 x 4032.
    for (view, lens) in [("front", 26.0), ("profile", 52.0)] {
        let f = cameras[view]["focal_px"].as_f64().unwrap();
        let truth = lens / 43.267 * 5040.0;
        assert!((f / truth - 1.0).abs() < 0.08, "{view}: {f} vs {truth}");
        assert!(cameras[view]["focal_sd_px"].as_f64().unwrap() > 0.0);
        assert!(
            cameras[view]["guess_from"]
                .as_str()
                .unwrap()
                .starts_with("EXIF")
        );
        assert!(cameras[view]["rms_px"].as_f64().unwrap() < 10.0);
    }
    let angle = cameras["angle_deg"].as_f64().unwrap();
    assert!((60.0..120.0).contains(&angle), "{angle}");
    // The resolved cameras are a calibrated pair that adapts to the same head.
    let text = std::fs::read_to_string(&resolved).unwrap();
    assert!(text.contains("\"calibrated-pair\""), "{text}");
    let o = adapt_to(&resolved, &d.join("again.glb"), &d.join("again.json"));
    assert!(o.status.success(), "{}", stderr(&o));
    let a: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("again.json")).unwrap()).unwrap();
    let pos = |v: &serde_json::Value| v["points"][0]["position_rig"].clone();
    let (p, q) = (pos(&r), pos(&a));
    for k in 0..3 {
        let (p, q) = (p[k].as_f64().unwrap(), q[k].as_f64().unwrap());
        assert!((p - q).abs() < 1e-6, "{p} vs {q}");
    }
}

#[test]
fn a_profile_photo_from_the_front_is_refused() {
    // The frontal marks given again as the profile's: views 0 degrees apart.
    let text = std::fs::read_to_string(phone_example()).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let mut same = v.clone();
    same["profile"]["points"] = v["front"]["points"].clone();
    same["front"].as_object_mut().unwrap().remove("image");
    same["profile"].as_object_mut().unwrap().remove("image");
    expect_bad_views("same-side", &same.to_string(), "degrees apart");
    let mut no_size = v.clone();
    no_size["profile"]
        .as_object_mut()
        .unwrap()
        .remove("size_px");
    expect_bad_views("no-size", &no_size.to_string(), "profile.size_px");
    let mut few = v.clone();
    let points = few["profile"]["points"].as_object_mut().unwrap();
    let keep: Vec<String> = points.keys().take(4).cloned().collect();
    points.retain(|k, _| keep.contains(k));
    expect_bad_views(
        "few",
        &few.to_string(),
        "profile view: 4 features are marked",
    );
}

#[test]
fn one_photo_gives_a_head_and_says_its_depth_is_a_guess() {
    let d = scratch("one-photo");
    let text = std::fs::read_to_string(phone_example()).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["profile"]["points"] = serde_json::json!({});
    v["profile"].as_object_mut().unwrap().remove("image");
    // Written elsewhere: the photo by its full path (for its EXIF lens).
    let views = d.join("front-only.json");
    v["front"]["image"] = serde_json::json!(root().join("assets/examples/phone-1/front.jpg"));
    std::fs::write(&views, v.to_string()).unwrap();
    let (out, report) = (d.join("head.glb"), d.join("report.json"));
    let o = adapt_to(&views, &out, &report);
    assert!(o.status.success(), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(err.contains("depth is a guess"), "{err}");
    assert!(out.exists());
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert_eq!(r["cameras"]["profile"]["marks"], 0, "{}", r["cameras"]);
}
