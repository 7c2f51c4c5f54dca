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
    for f in [
        "head.toml",
        "head.obj",
        "identity.modes",
        "expressions.modes",
    ] {
        std::fs::copy(head.join(f), s.join(f)).unwrap();
    }
    let mesh = std::fs::read(s.join("head.obj")).unwrap();
    let with_model =
        |out: &str| s.run(&["adapt", "--views", &v, "--model", "head.toml", "--out", out]);
    let o = with_model("head.obj");
    assert_refused(&o, "--out head.obj is the model's mesh");
    assert_eq!(std::fs::read(s.join("head.obj")).unwrap(), mesh);
    // The model's expressions, in a file named as a mesh.
    let expressions = std::fs::read(s.join("expressions.modes")).unwrap();
    std::fs::write(s.join("expr.glb"), &expressions).unwrap();
    let def = std::fs::read_to_string(s.join("head.toml")).unwrap();
    s.write(
        "head.toml",
        def.replacen("file = \"expressions.modes\"", "file = \"expr.glb\"", 1),
    );
    let o = with_model("expr.glb");
    assert_refused(&o, "--out expr.glb is the model's expressions");
    assert_eq!(std::fs::read(s.join("expr.glb")).unwrap(), expressions);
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
    assert_eq!(
        out,
        ["views.mtl", "views.obj", "views.png"],
        "the texture too"
    );
    let obj = std::fs::read_to_string(s.join("out/views.obj")).unwrap();
    assert!(
        obj.contains("mtllib views.mtl")
            && obj.lines().filter(|l| l.starts_with("v ")).count() > 10_000
    );
}

/// The PNG's width and height, from its header.
fn png_size(bytes: &[u8]) -> [u32; 2] {
    assert!(bytes.starts_with(b"\x89PNG\r\n\x1a\n"), "not a PNG");
    let word =
        |at: usize| u32::from_be_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]]);
    [word(16), word(20)]
}

#[test]
fn the_head_carries_the_photos_as_its_texture() {
    let s = Scratch::new("texture");
    let v = views_in(&s, "views.json");
    let o = s.run(&[
        "adapt",
        "--views",
        &v,
        "--out",
        "head.glb",
        "--report",
        "r.json",
        "--texture-size",
        "256",
        "--texture-sources",
        "sources.png",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(stderr(&o).contains("texture 256 x 256: "), "{}", stderr(&o));
    // The GLB: the image in its binary chunk, the material's base colour.
    let glb = gltf::Gltf::from_slice(&std::fs::read(s.join("head.glb")).unwrap()).unwrap();
    let material = glb.materials().next().unwrap();
    let texture = material
        .pbr_metallic_roughness()
        .base_color_texture()
        .unwrap()
        .texture();
    let gltf::image::Source::View { view, mime_type } = texture.source().source() else {
        panic!("the image is not embedded");
    };
    assert_eq!(mime_type, "image/png");
    let bin = glb.blob.as_deref().unwrap();
    assert_eq!(
        png_size(&bin[view.offset()..view.offset() + view.length()]),
        [256, 256]
    );
    assert_eq!(
        png_size(&std::fs::read(s.join("sources.png")).unwrap()),
        [256, 256]
    );
    // The report: the shares of the head's texels add up.
    let r: serde_json::Value =
        serde_json::from_slice(&std::fs::read(s.join("r.json")).unwrap()).unwrap();
    let t = &r["texture"];
    let sum = t["shares"]["photos"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .sum::<f64>()
        + t["shares"]["mirrored"].as_f64().unwrap()
        + t["shares"]["filled"].as_f64().unwrap();
    assert!((sum - 1.0).abs() < 1e-9, "{t}");
    assert!(t["shares"]["photos"][0].as_f64().unwrap() > 0.2, "{t}");
    // OBJ: the image beside it, named by the MTL, UVs inside the image.
    let o = s.run(&[
        "adapt",
        "--views",
        &v,
        "--out",
        "head.obj",
        "--texture-size",
        "128",
        "--texture-format",
        "jpeg",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let mtl = std::fs::read_to_string(s.join("head.mtl")).unwrap();
    assert!(mtl.contains("map_Kd head.jpg\n"), "{mtl}");
    assert!(
        std::fs::read(s.join("head.jpg"))
            .unwrap()
            .starts_with(&[0xFF, 0xD8])
    );
    let obj = std::fs::read_to_string(s.join("head.obj")).unwrap();
    for line in obj.lines().filter(|l| l.starts_with("vt ")) {
        let uv: Vec<f64> = line[3..].split(' ').map(|x| x.parse().unwrap()).collect();
        assert!(uv.iter().all(|c| (0.0..=1.0).contains(c)), "{line}");
    }
    // --no-texture: the grey head, as before.
    let o = s.run(&["adapt", "--views", &v, "--out", "grey.glb", "--no-texture"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let grey = gltf::Gltf::from_slice(&std::fs::read(s.join("grey.glb")).unwrap()).unwrap();
    assert_eq!(grey.images().count(), 0);
}

#[test]
fn a_photo_the_texture_cannot_use_costs_a_warning_not_the_head() {
    let s = Scratch::new("texture-missing");
    let v = views_in(&s, "views.json");
    std::fs::remove_file(s.join("profile.jpg")).unwrap();
    let o = s.run(&[
        "adapt",
        "--views",
        &v,
        "--out",
        "head.glb",
        "--texture-size",
        "64",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("warning: no texture from the profile photo: ") && e.contains("profile.jpg"),
        "{e}"
    );
    assert!(
        e.contains("texture 64 x 64: ") && e.contains("from the front photo"),
        "{e}"
    );
    // An OBJ's texture would replace the front photo: refused before any work.
    let o = s.run(&[
        "adapt",
        "--views",
        &v,
        "--out",
        "front.obj",
        "--texture-format",
        "jpeg",
    ]);
    assert_refused(&o, "--out's texture front.jpg is the front photo");
}

#[test]
fn the_head_carries_the_53_named_expressions_as_morph_targets() {
    let s = Scratch::new("expressions");
    let v = views_in(&s, "views.json");
    let o = s.run(&[
        "adapt", "--views", &v, "--out", "head.glb", "--report", "r.json",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let bytes = std::fs::read(s.join("head.glb")).unwrap();
    // The issue's bound, with the 2048 texture inside.
    assert!(bytes.len() < 20_000_000, "{} bytes", bytes.len());
    let glb = gltf::Glb::from_slice(&bytes).unwrap();
    let json: serde_json::Value = serde_json::from_slice(&glb.json).unwrap();
    let names: Vec<&str> = json["meshes"][0]["extras"]["targetNames"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n.as_str().unwrap())
        .collect();
    assert_eq!(names.len(), 53);
    for name in ["jawOpen", "eyeBlink_L", "mouthSmile_R", "browInnerUp_L"] {
        assert!(names.contains(&name), "{name}: {names:?}");
    }
    let r: serde_json::Value =
        serde_json::from_slice(&std::fs::read(s.join("r.json")).unwrap()).unwrap();
    assert_eq!(r["expressions"]["names"].as_array().unwrap().len(), 53);
    assert_eq!(r["expressions"]["transfer"], "copy");
    // jawOpen lowers the lower lip by centimetres (glTF: metres, y up).
    let (doc, buffers, _) = gltf::import_slice(&bytes).unwrap();
    let prim = doc.meshes().next().unwrap().primitives().next().unwrap();
    let reader = prim.reader(|b| Some(&buffers[b.index()]));
    let positions: Vec<[f32; 3]> = reader.read_positions().unwrap().collect();
    let jaw = names.iter().position(|n| *n == "jawOpen").unwrap();
    let (offsets, _, _) = reader.read_morph_targets().nth(jaw).unwrap();
    let offsets: Vec<[f32; 3]> = offsets.unwrap().collect();
    // ICT-FaceKit's jawOpen lowers the chin by 3.54 cm; this person is
    // adapted on the paper's rig, in cm, so the copy is that.
    let lowest = offsets.iter().map(|d| d[1]).fold(0f32, f32::min);
    assert!(
        (lowest + 0.0354).abs() < 0.001,
        "jawOpen's lowest offset {lowest} m"
    );
    // The forehead and the skull barely move with the jaw (under a millimetre).
    let top = positions.iter().map(|p| p[1]).fold(f32::MIN, f32::max);
    for (p, d) in positions.iter().zip(&offsets) {
        if p[1] > top - 0.08 {
            assert!(d.iter().all(|x| x.abs() < 1e-3), "{p:?} {d:?}");
        }
    }
    // --expressions none: no targets (and a transfer asked for with it
    // does nothing, which a warning says); an OBJ asked for them: a
    // warning.
    let o = s.run(&[
        "adapt",
        "--views",
        &v,
        "--out",
        "n.glb",
        "--expressions",
        "none",
        "--expression-transfer",
        "gradient",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("--expression-transfer has no effect"),
        "{}",
        stderr(&o)
    );
    let none = gltf::Gltf::from_slice(&std::fs::read(s.join("n.glb")).unwrap()).unwrap();
    let prim = none.meshes().next().unwrap().primitives().next().unwrap();
    assert_eq!(prim.morph_targets().count(), 0);
    let o = s.run(&[
        "adapt",
        "--views",
        &v,
        "--out",
        "head.obj",
        "--no-texture",
        "--expressions",
        "arkit",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("OBJ cannot carry the expressions"),
        "{}",
        stderr(&o)
    );
}

/// The positions and the morph targets' POSITION offsets of a GLB.
fn morph_targets(path: &std::path::Path) -> (Vec<[f32; 3]>, Vec<Vec<[f32; 3]>>) {
    let (doc, buffers, _) = gltf::import(path).unwrap();
    let prim = doc.meshes().next().unwrap().primitives().next().unwrap();
    let reader = prim.reader(|b| Some(&buffers[b.index()]));
    let positions = reader.read_positions().unwrap().collect();
    let targets = reader
        .read_morph_targets()
        .map(|(p, _, _)| p.unwrap().collect())
        .collect();
    (positions, targets)
}

#[test]
fn expressions_follow_the_views_units_and_the_frame() {
    let s = Scratch::new("expressions-units");
    let phone = root().join("assets/examples/phone-1");
    for f in ["front.jpg", "profile.jpg"] {
        std::fs::copy(phone.join(f), s.join(f)).unwrap();
    }
    let cm = std::fs::read_to_string(phone.join("views.json")).unwrap();
    s.write("cm.json", &cm);
    // The same marks, their known length and the head in millimetres.
    let mm = cm
        .replacen("\"units\": \"cm\"", "\"units\": \"mm\"", 1)
        .replacen("\"length\": 8.6", "\"length\": 86.0", 1);
    assert_ne!(mm, cm);
    s.write("mm.json", &mm);
    for (views, out, frame) in [
        ("cm.json", "cm.glb", "model"),
        ("mm.json", "mm.glb", "model"),
        ("cm.json", "world.glb", "world"),
    ] {
        let o = s.run(&[
            "adapt",
            "--views",
            views,
            "--out",
            out,
            "--no-texture",
            "--frame",
            frame,
        ]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    }
    let (p_cm, t_cm) = morph_targets(&s.join("cm.glb"));
    let (p_mm, t_mm) = morph_targets(&s.join("mm.glb"));
    let (_, t_world) = morph_targets(&s.join("world.glb"));
    assert_eq!(t_cm.len(), 53);
    let gap = |a: &[f32; 3], b: &[f32; 3]| {
        ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
    };
    let norm = |a: &[f32; 3]| gap(a, &[0.0; 3]);
    // Both give the same metric head and offsets (to the estimate's own
    // rounding), the world frame the same offsets turned.
    let worst = p_cm
        .iter()
        .zip(&p_mm)
        .map(|(a, b)| gap(a, b))
        .fold(0f32, f32::max);
    assert!(worst < 1e-5, "{worst} m");
    for k in 0..53 {
        for v in 0..p_cm.len() {
            let (c, m, w) = (&t_cm[k][v], &t_mm[k][v], &t_world[k][v]);
            assert!(gap(c, m) < 1e-6, "{k} {v}: {c:?} {m:?}");
            assert!((norm(c) - norm(w)).abs() < 1e-6, "{k} {v}: {c:?} {w:?}");
        }
    }
}
