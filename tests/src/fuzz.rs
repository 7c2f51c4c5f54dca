//! A mutational fuzzer for every parser faceadapt has, on stable Rust: each
//! run starts from real inputs (the example views, a `.pts` file, a
//! definition, OBJ, glTF and GLB meshes, a modes file), mutates them —
//! bytes flipped, inserted, deleted, repeated, spliced, numbers and tokens
//! that break parsers put in, JSON values replaced, keys renamed — and
//! checks that the parser answers (a value or an error) without panicking
//! and quickly. `cargo test` runs it briefly; `scripts/fuzz.sh` for long.
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;
use std::time::{Duration, Instant};

use face_core::io::IoError;
use face_core::io::definition::parse_model;
use face_core::io::gltf_mesh::parse_gltf;
use face_core::io::obj::parse_obj;
use face_core::io::pts::parse_pts;
use face_core::io::views::parse_views;
use face_core::modes::Modes;
use nalgebra::Point3;

use crate::root;

/// The parsers, by name.
pub const PARSERS: &[&str] = &["views", "pts", "definition", "obj", "gltf", "modes"];

/// What a fuzzing run found.
#[derive(Debug, Default)]
pub struct Findings {
    /// Inputs tried.
    pub runs: u64,
    /// Of them, accepted.
    pub accepted: u64,
    /// Distinct error messages (their first 40 characters, numbers masked).
    pub error_kinds: usize,
    /// Inputs that panicked, with the panic's message.
    pub panics: Vec<(Vec<u8>, String)>,
    /// The slowest input's time.
    pub slowest: Duration,
}

impl Findings {
    /// Panics (failing the test) if an input panicked `parser` or took a
    /// second or more, or if the mutations reached few of its errors.
    pub fn assert_clean(&self, parser: &str) {
        let shown: Vec<String> = self
            .panics
            .iter()
            .take(3)
            .map(|(input, m)| {
                format!(
                    "{m}: {:?}",
                    String::from_utf8_lossy(&input[..input.len().min(300)])
                )
            })
            .collect();
        assert!(
            self.panics.is_empty(),
            "{parser}: {} panics, e.g. {shown:#?}",
            self.panics.len()
        );
        assert!(
            self.slowest < Duration::from_secs(1),
            "{parser}: an input took {:?}",
            self.slowest
        );
        assert!(
            self.error_kinds > 3,
            "{parser}: the mutations reach few errors ({})",
            self.error_kinds
        );
    }

    /// The run as a row of docs/reliability.md's table.
    pub fn row(&self, parser: &str, seconds: f64) -> String {
        format!(
            "| {parser} | {seconds:.0} | {} | {:.0} | {} | {} | {} | {:.1} ms |",
            self.runs,
            self.runs as f64 / seconds,
            self.accepted,
            self.error_kinds,
            self.panics.len(),
            self.slowest.as_secs_f64() * 1e3
        )
    }
}

/// A xorshift generator: deterministic per seed, no dependency.
pub struct Rng(u64);

impl Rng {
    /// A generator from `seed`.
    pub fn new(seed: u64) -> Rng {
        Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    /// A number below `n` (0 for `n` = 0).
    pub fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            0
        } else {
            (self.next() % n as u64) as usize
        }
    }
}

/// Tokens that break parsers: extreme and non-numbers, empty and
/// unbalanced structure, escapes, separators, encodings.
const TOKENS: &[&str] = &[
    "1e308",
    "-1e308",
    "1e-320",
    "NaN",
    "inf",
    "-0",
    "4294967295",
    "4294967296",
    "-1",
    "0",
    "1.5",
    "18446744073709551616",
    "\"\"",
    "{}",
    "[]",
    "[",
    "{",
    "]",
    "}",
    ",",
    ":",
    "\"",
    "\\",
    "\\u0000",
    "\u{feff}",
    "\n",
    "\r\n",
    "\t",
    " ",
    "%zz",
    "%00",
    "data:,",
    "data:;base64,AAAA",
    "../",
    "/",
    "=",
    "#",
    "[[",
    "]]",
    "v ",
    "f ",
    "vt ",
    "f 0 0 0",
    "f -1 -2 -3",
    "f 1/1 2/2 3/3",
    "n_points: 68",
    "true",
    "null",
    "\u{1b}[31m",
    "\u{0}",
    "glTF",
    "JSON",
    "BIN\u{0}",
];

/// `seed` mutated once to five times.
pub fn mutate(rng: &mut Rng, seed: &[u8], others: &[Vec<u8>]) -> Vec<u8> {
    let mut b = seed.to_vec();
    for _ in 0..=rng.below(5) {
        let at = rng.below(b.len() + 1);
        match rng.below(9) {
            0 if !b.is_empty() => {
                let i = rng.below(b.len());
                b[i] ^= 1 << rng.below(8);
            }
            1 => b.insert(at, rng.below(256) as u8),
            2 => {
                let end = (at + 1 + rng.below(64)).min(b.len());
                b.drain(at.min(end)..end);
            }
            3 => {
                let end = (at + 1 + rng.below(256)).min(b.len());
                let piece = b[at.min(end)..end].to_vec();
                for _ in 0..=rng.below(8) {
                    b.splice(at..at, piece.iter().copied());
                }
            }
            4 | 5 => {
                let t = TOKENS[rng.below(TOKENS.len())].as_bytes();
                // Replace a number or word at `at`, or insert.
                let end = b[at..]
                    .iter()
                    .position(|c| !(c.is_ascii_alphanumeric() || b".-+e".contains(c)))
                    .map_or(b.len(), |k| at + k);
                b.splice(at..end, t.iter().copied());
            }
            6 if !others.is_empty() => {
                let o = &others[rng.below(others.len())];
                let from = rng.below(o.len());
                let end = (from + rng.below(512)).min(o.len());
                b.splice(at..at, o[from..end].iter().copied());
            }
            7 => b.truncate(at),
            _ => {
                if let Some(j) = json_mutated(rng, &b) {
                    b = j;
                }
            }
        }
    }
    b
}

/// A JSON document with one value replaced, key renamed or removed.
fn json_mutated(rng: &mut Rng, bytes: &[u8]) -> Option<Vec<u8>> {
    let mut v: serde_json::Value = serde_json::from_slice(bytes).ok()?;
    // A random node, as a JSON pointer.
    let mut pointer = String::new();
    let mut node = &v;
    for _ in 0..rng.below(6) {
        let (step, next) = match node {
            serde_json::Value::Object(m) if !m.is_empty() => {
                let (k, next) = m.iter().nth(rng.below(m.len()))?;
                (k.replace('~', "~0").replace('/', "~1"), next)
            }
            serde_json::Value::Array(a) if !a.is_empty() => {
                let i = rng.below(a.len());
                (i.to_string(), &a[i])
            }
            _ => break,
        };
        pointer = format!("{pointer}/{step}");
        node = next;
    }
    let node = v.pointer_mut(&pointer)?;
    let replacement = match rng.below(8) {
        0 => serde_json::json!(null),
        1 => serde_json::json!(-1),
        2 => serde_json::json!(1e308),
        3 => serde_json::json!(4294967295u64),
        4 => serde_json::json!("x"),
        5 => serde_json::json!([]),
        6 => serde_json::json!({}),
        _ => match node {
            serde_json::Value::Object(m) if !m.is_empty() => {
                let k = m.keys().nth(rng.below(m.len()))?.clone();
                let val = m.remove(&k)?;
                if rng.below(2) == 0 {
                    m.insert(format!("{k}x"), val);
                }
                return serde_json::to_vec(&v).ok();
            }
            _ => serde_json::json!(0),
        },
    };
    *node = replacement;
    serde_json::to_vec(&v).ok()
}

/// An error standing in for a file the fuzzed input names.
fn no_file(p: &Path) -> IoError {
    IoError::Parse {
        path: p.to_path_buf(),
        line: 0,
        message: "no files while fuzzing".into(),
    }
}

const TETRA: &str = "v 0 0 0\nv 4 0 0\nv 0 5 0\nv 0 0 3\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";

fn tetra(_: &Path) -> Result<face_core::model::Mesh, IoError> {
    parse_obj(TETRA, Path::new("tetra.obj"))
}

/// The vertices of the fuzzed modes.
const MODE_VERTICES: usize = 4;

/// The seed inputs of `parser`.
pub fn seeds(parser: &str) -> Vec<Vec<u8>> {
    let read = |p: &str| {
        let path = root().join(p);
        std::fs::read(&path).unwrap_or_else(|e| panic!("the fuzzer's seed {}: {e}", path.display()))
    };
    match parser {
        "views" => vec![
            read("assets/examples/person-1/views.json"),
            read("assets/examples/phone-1/views.json"),
        ],
        "pts" => {
            let mut pts = String::from("version: 1\nn_points: 68\n{\n");
            for i in 0..68 {
                pts.push_str(&format!("{}.5 {}\n", 900 + 3 * i, 1400 + 2 * i));
            }
            vec![(pts + "}\n").into_bytes()]
        }
        "definition" => {
            let doc = String::from_utf8(read("docs/formats.md")).unwrap_or_default();
            let block = doc
                .find("```toml\n")
                .and_then(|s| Some(doc[s + 8..s + 8 + doc[s + 8..].find("```")?].to_string()))
                .unwrap_or_default();
            let head = String::from_utf8(read("assets/ict-head/head.toml")).unwrap_or_default();
            vec![
                block.into_bytes(),
                head.replace("mesh = \"head.obj\"", "mesh = \"tetra.obj\"")
                    .into_bytes(),
            ]
        }
        "obj" => {
            let cube = "# a cube\nmtllib c.mtl\no cube\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n\
                vt 0 0\nvt 1 0\nvt 1 1\nvn 0 0 1\nusemtl skin\nf 1/1/1 2/2/1 3/3/1 4/1/1\nf 5 6 7\nf -1 -2 -3\nf 1//1 5//1 8//1\n";
            vec![TETRA.as_bytes().to_vec(), cube.as_bytes().to_vec()]
        }
        "gltf" => {
            let mesh = tetra(Path::new("t")).unwrap_or_else(|_| unreachable_mesh());
            let positions: Vec<Point3<f64>> = mesh.positions.clone();
            let glb = face_core::io::export::glb_bytes(&mesh, &positions, "fuzz");
            let json = br#"{"asset":{"version":"2.0"},"buffers":[{"uri":"data:application/octet-stream;base64,AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAgD8AAAAA","byteLength":36}],"bufferViews":[{"buffer":0,"byteLength":36}],"accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}],"meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}]}"#;
            vec![glb, json.to_vec()]
        }
        _ => {
            // Three modes of four vertices, quantised (face-modes/1), and raw f32.
            let data: Vec<f32> = (0..36).map(|i| (i as f32 * 0.37).sin()).collect();
            let modes = Modes::from_mode_major(3, MODE_VERTICES, &data)
                .map(|m| m.to_bytes())
                .unwrap_or_default();
            vec![modes, data.iter().flat_map(|f| f.to_le_bytes()).collect()]
        }
    }
}

fn unreachable_mesh() -> face_core::model::Mesh {
    face_core::model::Mesh {
        positions: vec![Point3::origin(); 3],
        triangles: vec![[0, 1, 2]],
        uvs: None,
    }
}

/// Runs `parser` on `input`: `Ok(())` accepted, `Err` its error message.
pub fn parse(parser: &str, input: &[u8]) -> Result<(), String> {
    let text = String::from_utf8_lossy(input);
    let p = Path::new("fuzz/input");
    let e = |e: IoError| e.to_string();
    match parser {
        "views" => parse_views(&text, p).map(drop).map_err(e),
        "pts" => parse_pts(&text, p).map(drop).map_err(e),
        "definition" => parse_model(&text, p, &tetra, &|q| Err(no_file(q)))
            .map(drop)
            .map_err(e),
        "obj" => parse_obj(&text, p).map(drop).map_err(e),
        "gltf" => parse_gltf(input, p, &|q| Err(no_file(q)))
            .map(drop)
            .map_err(e),
        _ => Modes::from_bytes(input, MODE_VERTICES)
            .map(drop)
            .map_err(|e| e.to_string()),
    }
}

/// `parse` on `input`: `Ok(true)` accepted, `Ok(false)` an error (its
/// message in `message`), `Err` a panic's message.
pub fn try_parse(
    parse: &dyn Fn(&[u8]) -> Result<(), String>,
    input: &[u8],
    message: &mut String,
) -> Result<bool, String> {
    match catch_unwind(AssertUnwindSafe(|| parse(input))) {
        Ok(Ok(())) => Ok(true),
        Ok(Err(m)) => {
            *message = m;
            Ok(false)
        }
        Err(panic) => Err(panic
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_default()),
    }
}

/// Fuzzes one of [`PARSERS`] for `budget` or `max_runs` inputs, whichever
/// ends first.
pub fn fuzz(parser: &str, seed: u64, budget: Duration, max_runs: u64) -> Findings {
    fuzz_with(
        &seeds(parser),
        &|input| parse(parser, input),
        seed,
        budget,
        max_runs,
    )
}

/// Fuzzes `parse` from `corpus`, as [`fuzz`].
pub fn fuzz_with(
    corpus: &[Vec<u8>],
    parse: &dyn Fn(&[u8]) -> Result<(), String>,
    seed: u64,
    budget: Duration,
    max_runs: u64,
) -> Findings {
    let mut rng = Rng::new(seed);
    let mut found = Findings::default();
    let mut kinds = std::collections::HashSet::new();
    let start = Instant::now();
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let mut message = String::new();
    while found.runs < max_runs && start.elapsed() < budget {
        let s = &corpus[rng.below(corpus.len())];
        let input = mutate(&mut rng, s, corpus);
        let t = Instant::now();
        match try_parse(parse, &input, &mut message) {
            Ok(true) => found.accepted += 1,
            Ok(false) => {
                let kind: String = message
                    .chars()
                    .map(|c| if c.is_ascii_digit() { '#' } else { c })
                    .take(40)
                    .collect();
                kinds.insert(kind);
            }
            Err(m) => found.panics.push((input.clone(), m)),
        }
        found.slowest = found.slowest.max(t.elapsed());
        found.runs += 1;
    }
    std::panic::set_hook(hook);
    found.error_kinds = kinds.len();
    found
}
