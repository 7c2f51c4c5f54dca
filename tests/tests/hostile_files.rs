//! Every kind of file the CLI reads, given as something that is not a
//! file, or is too large: a FIFO (which would block for ever), a device
//! (which would never end), a directory, a sparse file over the size
//! limit. Each is refused at once with exit 2 and one message naming the
//! file, and the good output already there is not touched.
#![allow(clippy::unwrap_used, clippy::expect_used)]
use std::path::{Path, PathBuf};

use faceadapt_tests::{Scratch, assert_refused, mkfifo, root, stderr};

/// The kinds of input, each a good set-up in a scratch directory with the
/// file of that kind at the returned name (to be replaced), and the
/// arguments that read it.
const KINDS: &[&str] = &[
    "views",
    "pts",
    "definition",
    "obj",
    "glb",
    "gltf buffer",
    "modes",
    "manifest",
];

/// A one-triangle glTF whose buffer is `buf.bin`.
const GLTF: &str = r#"{"asset":{"version":"2.0"},"buffers":[{"uri":"buf.bin","byteLength":36}],
"bufferViews":[{"buffer":0,"byteLength":36}],
"accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}],
"meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}]}"#;

fn set_up(s: &Scratch, kind: &str) -> (PathBuf, Vec<String>) {
    let views = root().join("assets/examples/person-1/views.json");
    let mut text = std::fs::read_to_string(&views).unwrap();
    let head = root().join("assets/ict-head");
    let definition = std::fs::read_to_string(head.join("head.toml")).unwrap();
    let mut args: Vec<String> = vec!["adapt".into(), "--views".into(), "views.json".into()];
    let target = match kind {
        "views" => "views.json",
        "pts" => {
            text = text.replacen(
                "\"image\": \"front.jpg\",",
                "\"image\": \"front.jpg\", \"pts\": \"front.pts\",",
                1,
            );
            "front.pts"
        }
        "manifest" => {
            args = vec![
                "adapt".into(),
                "--batch".into(),
                "people.jsonl".into(),
                "--out-dir".into(),
                "out".into(),
            ];
            "people.jsonl"
        }
        model => {
            let (mesh, target) = match model {
                "definition" => ("head.obj", "head.toml"),
                "obj" => ("head.obj", "head.obj"),
                "glb" => ("head.glb", "head.glb"),
                "gltf buffer" => ("head.gltf", "buf.bin"),
                _ => ("head.obj", "identity.modes"),
            };
            let mut def =
                definition.replacen("mesh = \"head.obj\"", &format!("mesh = \"{mesh}\""), 1);
            if model != "modes" {
                def = def.replacen("modes = \"identity.modes\"", "", 1);
            }
            s.write("head.toml", def);
            std::fs::copy(head.join("head.obj"), s.join("head.obj")).unwrap();
            for f in ["identity.modes", "expressions.modes"] {
                std::fs::copy(head.join(f), s.join(f)).unwrap();
            }
            s.write("head.gltf", GLTF);
            args.extend(["--model".into(), "head.toml".into()]);
            target
        }
    };
    s.write("views.json", text);
    s.write("people.jsonl", "\"views.json\"\n");
    std::fs::create_dir_all(s.join("out")).unwrap();
    if !args.contains(&"--batch".to_string()) {
        args.extend(["--out".into(), "out/head.glb".into()]);
    }
    (s.join(target), args)
}

/// What a hostile stand-in is made of, and what the message must say.
const HOSTILE: &[(&str, &str)] = &[
    ("fifo", "not a regular file"),
    ("device", "not a regular file"),
    ("directory", "a directory"),
    ("too large", "faceadapt reads at most"),
];

fn make_hostile(path: &Path, how: &str, kind: &str) -> bool {
    let _ = std::fs::remove_file(path);
    match how {
        "fifo" => mkfifo(path),
        "device" => std::os::unix::fs::symlink("/dev/zero", path).is_ok(),
        "directory" => std::fs::create_dir(path).is_ok(),
        _ => {
            let limit = match kind {
                "views" | "pts" | "definition" | "manifest" => 16 << 20,
                _ => 256 << 20,
            };
            let f = std::fs::File::create(path).unwrap();
            f.set_len(limit + 1).is_ok()
        }
    }
}

#[cfg(unix)]
#[test]
fn no_input_blocks_never_ends_or_is_read_beyond_its_limit() {
    for &kind in KINDS {
        for &(how, want) in HOSTILE {
            let s = Scratch::new(&format!("{}-{how}", kind.replace(' ', "-")));
            let (target, args) = set_up(&s, kind);
            if !make_hostile(&target, how, kind) {
                eprintln!("skipped {kind} as {how}: this system cannot make one");
                continue;
            }
            // Where the run would write: the batch names its output after the views.
            let out = if kind == "manifest" {
                "out/views.glb"
            } else {
                "out/head.glb"
            };
            let good = s.write(out, b"a good head from before");
            let args: Vec<&str> = args.iter().map(String::as_str).collect();
            let t = std::time::Instant::now();
            let o = s.run(&args);
            let name = target.file_name().unwrap().to_string_lossy().into_owned();
            assert_refused(&o, want);
            assert!(
                stderr(&o).contains(&name),
                "{kind} as {how}: the message names {name}: {}",
                stderr(&o)
            );
            assert!(
                t.elapsed().as_secs() < 10,
                "{kind} as {how}: {:?}",
                t.elapsed()
            );
            assert_eq!(
                std::fs::read(&good).unwrap(),
                b"a good head from before",
                "{kind} as {how}"
            );
            let out: Vec<_> = std::fs::read_dir(s.join("out")).unwrap().collect();
            assert_eq!(out.len(), 1, "{kind} as {how}: nothing else written");
        }
    }
}

#[cfg(unix)]
#[test]
fn a_photo_that_is_a_fifo_costs_only_its_focal_guess() {
    let s = Scratch::new("photo-fifo");
    let views = root().join("assets/examples/phone-1");
    for f in ["views.json", "profile.jpg"] {
        std::fs::copy(views.join(f), s.join(f)).unwrap();
    }
    if !mkfifo(&s.join("front.jpg")) {
        eprintln!("skipped: no mkfifo");
        return;
    }
    let o = s.run(&["adapt", "--views", "views.json", "--out", "head.glb"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(s.join("head.glb").is_file());
}
