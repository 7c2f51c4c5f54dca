//! The project file's parser fuzzed (faceadapt-tests' mutational fuzzer):
//! no input panics. Briefly in `cargo test`; `FUZZ_SECONDS=600` for long
//! (`scripts/fuzz.sh`).
#![allow(clippy::unwrap_used, clippy::expect_used)]
use std::path::Path;
use std::time::{Duration, Instant};

use face_app::project::{Settings, parse_project, project_json, read_project};
use faceadapt_tests::fuzz::fuzz_with;

#[test]
fn no_mutated_project_panics_the_parser() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let views = root.join("assets/examples/phone-1/views.json");
    let doc = read_project(&views).unwrap().doc;
    // A short name, so that the kinds of error differ in their first words.
    let path = Path::new("p.faceproj.json").to_path_buf();
    let project = project_json(&doc, &Settings::default(), &path, Some(&views));
    let corpus = vec![project.into_bytes(), std::fs::read(&views).unwrap()];
    let seconds: u64 = std::env::var("FUZZ_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0);
    let (budget, runs) = match seconds {
        0 => (Duration::from_secs(20), 3000),
        s => (Duration::from_secs(s), u64::MAX),
    };
    let parse = |input: &[u8]| parse_project(&String::from_utf8_lossy(input), &path).map(drop);
    let t = Instant::now();
    let f = fuzz_with(&corpus, &parse, 11, budget, runs);
    f.assert_clean("project");
    println!("{}", f.row("project", t.elapsed().as_secs_f64()));
}
