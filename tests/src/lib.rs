//! Support for the end-to-end tests in `tests/tests` (face-cli's
//! integration tests): the `face-cli` binary run with a time limit;
//! scratch directories.
// Test support: a failed unwrap is a failed test.
#![allow(clippy::unwrap_used, clippy::expect_used)]
pub mod fuzz;

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

/// The workspace's root.
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The example person on the paper's rig.
pub fn example_views() -> PathBuf {
    root().join("assets/examples/person-1/views.json")
}

/// A model definition without its `[expressions]` table (the shipped
/// head's: a header, `file` and `names`).
pub fn without_expressions(definition: &str) -> String {
    let mut skip = false;
    let mut out = String::new();
    for line in definition.lines() {
        if line.starts_with('[') {
            skip = line == "[expressions]";
        }
        if !skip {
            out.push_str(line);
            out.push('\n');
        }
    }
    out
}

/// The `face-cli` binary of this build's profile. The end-to-end tests
/// are face-cli's integration tests (its Cargo.toml names the files in
/// tests/tests), so cargo has built it, with the tests' features, first.
pub fn face_cli() -> &'static Path {
    static BIN: OnceLock<PathBuf> = OnceLock::new();
    BIN.get_or_init(|| {
        // target/<profile>/deps/<this test> -> target/<profile>/face-cli
        let exe = std::env::current_exe().unwrap();
        let dir = exe.parent().and_then(Path::parent).unwrap();
        let bin = dir.join(format!("face-cli{}", std::env::consts::EXE_SUFFIX));
        assert!(
            bin.is_file(),
            "{} is missing: run the end-to-end tests as face-cli's (cargo test -p face-cli)",
            bin.display()
        );
        bin
    })
}

/// How long a run may take before it counts as hung.
pub const HANG: Duration = Duration::from_secs(60);

/// `face-cli` with `args` in `dir`, `stdin` fed to it; panics if it runs
/// longer than [`HANG`] (it is killed first).
pub fn run_in(dir: &Path, args: &[&str], stdin: &[u8]) -> Output {
    let mut child = Command::new(face_cli())
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("face-cli starts");
    let mut input = child.stdin.take().unwrap();
    let _ = input.write_all(stdin);
    drop(input);
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > HANG {
            child.kill().unwrap();
            panic!("face-cli {args:?} hung (killed after {HANG:?})");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

/// The run's standard error.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Asserts the run failed on bad input: exit 2, no panic, one line
/// (`error: ...`) containing `want`.
pub fn assert_refused(o: &Output, want: &str) {
    let e = stderr(o);
    assert_eq!(
        o.status.code(),
        Some(2),
        "wanted exit 2 for '{want}', got: {e}"
    );
    assert!(!e.contains("panicked"), "a panic: {e}");
    let errors: Vec<&str> = e.lines().filter(|l| l.starts_with("error:")).collect();
    assert_eq!(errors.len(), 1, "one error line: {e}");
    assert!(errors[0].contains(want), "wanted '{want}' in: {e}");
}

/// A fresh scratch directory for one test, removed when dropped.
pub struct Scratch(pub PathBuf);

impl Scratch {
    /// A new, empty directory named after `name`.
    pub fn new(name: &str) -> Scratch {
        let d = std::env::temp_dir().join(format!("faceadapt-e2e-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        Scratch(d)
    }
    /// A path in it.
    pub fn join(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }
    /// Writes `bytes` to `name` in it, returning the path.
    pub fn write(&self, name: &str, bytes: impl AsRef<[u8]>) -> PathBuf {
        let p = self.join(name);
        if let Some(d) = p.parent() {
            std::fs::create_dir_all(d).unwrap();
        }
        std::fs::write(&p, bytes).unwrap();
        p
    }
    /// The names of the files in it, sorted.
    pub fn names(&self) -> Vec<String> {
        let mut n: Vec<String> = std::fs::read_dir(&self.0)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        n.sort();
        n
    }
    /// `face-cli` with `args`, run in this directory.
    pub fn run(&self, args: &[&str]) -> Output {
        run_in(&self.0, args, b"")
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Makes a FIFO at `path`; false where the system cannot.
pub fn mkfifo(path: &Path) -> bool {
    Command::new("mkfifo")
        .arg(path)
        .status()
        .is_ok_and(|s| s.success())
}
