//! What a run writes: never over one of its inputs, all of its files or
//! none, inside the batch's directory, under names that cannot collide.
#![allow(clippy::unwrap_used, clippy::expect_used)]
use faceadapt_tests::{Scratch, assert_refused, example_views, root, run_in, stderr};

/// The example views (and photos) copied into `s` as `name`.
fn views_in(s: &Scratch, name: &str) -> String {
    std::fs::copy(example_views(), s.join(name)).unwrap();
    for f in ["front.jpg", "profile.jpg"] {
        std::fs::copy(example_views().with_file_name(f), s.join(f)).unwrap();
    }
    name.to_string()
}

#[test]
fn no_output_replaces_an_input() {
    let s = Scratch::new("clobber");
    let v = views_in(&s, "views.json");
    let before = std::fs::read(s.join(&v)).unwrap();
    let o = s.run(&[
        "adapt",
        "--views",
        &v,
        "--out",
        "head.glb",
        "--report",
        "./views.json",
    ]);
    assert_refused(
        &o,
        "--report ./views.json is the views file (views.json): refusing to overwrite an input",
    );
    // A views file whose name ends in .glb.
    let g = views_in(&s, "views.glb");
    let o = s.run(&["adapt", "--views", &g, "--out", "views.glb"]);
    assert_refused(&o, "--out views.glb is the views file");
    // A photo (named as a mesh may be).
    std::fs::copy(s.join("front.jpg"), s.join("front.glb")).unwrap();
    let text = std::fs::read_to_string(s.join(&v))
        .unwrap()
        .replacen("front.jpg", "front.glb", 1);
    s.write("photo.json", text);
    let o = s.run(&["adapt", "--views", "photo.json", "--out", "front.glb"]);
    assert_refused(&o, "--out front.glb is the front photo");
    // Two outputs in one file.
    let o = s.run(&[
        "adapt",
        "--views",
        &v,
        "--out",
        "head.glb",
        "--report",
        "r.json",
        "--resolved-views",
        "r.json",
    ]);
    assert_refused(&o, "--resolved-views r.json is also --report");
    // The model's own mesh.
    let head = root().join("assets/ict-head");
    for f in ["head.toml", "head.obj", "identity.modes"] {
        std::fs::copy(head.join(f), s.join(f)).unwrap();
    }
    let mesh = std::fs::read(s.join("head.obj")).unwrap();
    let o = s.run(&[
        "adapt",
        "--views",
        &v,
        "--model",
        "head.toml",
        "--out",
        "head.obj",
    ]);
    assert_refused(&o, "--out head.obj is the model's mesh");
    assert_eq!(std::fs::read(s.join("head.obj")).unwrap(), mesh);
    assert_eq!(std::fs::read(s.join(&v)).unwrap(), before);
}

#[test]
fn a_failed_run_changes_no_output() {
    let s = Scratch::new("all-or-none");
    let v = views_in(&s, "views.json");
    s.write("head.glb", b"good");
    // The report cannot be written: the GLB is not replaced either.
    std::fs::create_dir(s.join("report.json")).unwrap();
    let o = s.run(&[
        "adapt",
        "--views",
        &v,
        "--out",
        "head.glb",
        "--report",
        "report.json",
    ]);
    assert_refused(&o, "report.json: is a directory");
    assert_eq!(std::fs::read(s.join("head.glb")).unwrap(), b"good");
    // An OBJ whose material file cannot be written leaves no OBJ.
    std::fs::create_dir(s.join("head.mtl")).unwrap();
    let o = s.run(&["adapt", "--views", &v, "--out", "head.obj"]);
    assert_refused(&o, "head.mtl: is a directory");
    assert!(!s.join("head.obj").exists());
    let mut names = s.names();
    names.retain(|n| n.starts_with('.'));
    assert!(names.is_empty(), "temporary files left: {names:?}");
    // The longest name a file system allows is written.
    let long = format!("{}.glb", "h".repeat(250));
    let o = s.run(&["adapt", "--views", &v, "--out", &long]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(s.join(&long).is_file());
}

#[test]
fn batch_outputs_stay_inside_the_directory_under_distinct_names() {
    let s = Scratch::new("batch-names");
    let v = views_in(&s, "views.json");
    std::fs::create_dir(s.join("out")).unwrap();
    for (manifest, want) in [
        (
            r#"{"views":"views.json","name":"../x"}"#.to_string(),
            "the output name '../x' leads out of --out-dir",
        ),
        (
            r#"{"views":"views.json","name":"/abs/x"}"#.to_string(),
            "the output name '/abs/x' is absolute",
        ),
        (
            r#"{"views":"views.json","name":"x"}"#.to_string()
                + "\n"
                + r#"{"views":"views.json","name":"./x"}"#,
            "people.jsonl:2: the output name './x' is used twice",
        ),
        (
            r#"{"views":"views.json","name":"y"}"#.to_string()
                + "\n"
                + r#"{"views":"views.json","name":"sub/../y"}"#,
            "the output name 'sub/../y' is used twice",
        ),
        (
            "\n\n".to_string(),
            "people.jsonl: the manifest lists no views files",
        ),
    ] {
        s.write("people.jsonl", manifest);
        let o = s.run(&["adapt", "--batch", "people.jsonl", "--out-dir", "out"]);
        assert_refused(&o, want);
        assert!(!s.join("x.glb").exists() && !s.join("abs").exists());
        assert_eq!(std::fs::read_dir(s.join("out")).unwrap().count(), 0);
    }
    // A misspelt key is an error, not a name taken from the file name.
    s.write("people.jsonl", r#"{"views":"views.json","nmae":"x"}"#);
    let o = s.run(&["adapt", "--batch", "people.jsonl", "--out-dir", "out"]);
    assert_refused(&o, "people.jsonl:1: expected a JSON string or");
    // A link inside --out-dir that leads out of it.
    #[cfg(unix)]
    {
        std::fs::create_dir(s.join("elsewhere")).unwrap();
        std::os::unix::fs::symlink(s.join("elsewhere"), s.join("out/link")).unwrap();
        s.write("people.jsonl", r#"{"views":"views.json","name":"link/x"}"#);
        let o = s.run(&["adapt", "--batch", "people.jsonl", "--out-dir", "out"]);
        assert!(
            stderr(&o).contains("the folder leads out of --out-dir"),
            "{}",
            stderr(&o)
        );
        assert_eq!(o.status.code(), Some(2));
        assert_eq!(std::fs::read_dir(s.join("elsewhere")).unwrap().count(), 0);
    }
    let _ = v;
}

#[test]
fn batch_writes_obj_and_reads_a_manifest_from_standard_input() {
    let s = Scratch::new("batch-obj");
    views_in(&s, "views.json");
    std::fs::create_dir(s.join("out")).unwrap();
    // Relative paths of a manifest on standard input start from the
    // working directory.
    let o = run_in(
        &s.0,
        &[
            "adapt",
            "--batch",
            "-",
            "--out-dir",
            "out",
            "--format",
            "obj",
        ],
        b"\"views.json\"\n",
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let mut out: Vec<String> = std::fs::read_dir(s.join("out"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    out.sort();
    assert_eq!(out, ["views.mtl", "views.obj"]);
    let obj = std::fs::read_to_string(s.join("out/views.obj")).unwrap();
    assert!(
        obj.contains("mtllib views.mtl")
            && obj.lines().filter(|l| l.starts_with("v ")).count() > 10_000
    );
}
