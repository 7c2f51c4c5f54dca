//! `--batch`: many views files, all cores, one summary.
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use anyhow::anyhow;
use face_core::io::views::read_views;
use rayon::prelude::*;
use serde::Deserialize;

use face_core::io::output::MESH_EXTENSIONS;

use crate::job::{adapt_and_write, check_output, load_model};
use crate::{AdaptArgs, Failure};

#[derive(Deserialize)]
#[serde(untagged)]
enum Line {
    Path(String),
    Entry { views: String, name: Option<String> },
}

struct Case {
    line: usize,
    views: PathBuf,
    out: PathBuf,
}

fn cases(manifest: &Path, out_dir: &Path, ext: &str) -> Result<Vec<Case>, Failure> {
    let text = std::fs::read_to_string(manifest)
        .map_err(|e| Failure::Input(anyhow!("{}: {e}", manifest.display())))?;
    let base = manifest.parent().unwrap_or(Path::new("."));
    let mut names = BTreeSet::new();
    let mut out = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let raw = raw.trim();
        if raw.is_empty() {
            continue;
        }
        let bad = |m: String| Failure::Input(anyhow!("{}:{}: {m}", manifest.display(), i + 1));
        let line: Line = serde_json::from_str(raw)
            .map_err(|e| bad(format!("expected a JSON string or {{\"views\": ...}}: {e}")))?;
        let (views, name) = match line {
            Line::Path(p) => (p, None),
            Line::Entry { views, name } => (views, name),
        };
        let views = base.join(views);
        let name = name.unwrap_or_else(|| {
            let stem = views
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            match (stem.as_str(), views.parent().and_then(|p| p.file_name())) {
                ("views", Some(dir)) => dir.to_string_lossy().into_owned(),
                _ => stem,
            }
        });
        if !names.insert(name.clone()) {
            return Err(bad(format!(
                "the output name '{name}' is used twice (give each line a \"name\")"
            )));
        }
        out.push(Case {
            line: i + 1,
            views,
            out: out_dir.join(format!("{name}.{ext}")),
        });
    }
    Ok(out)
}

pub(crate) fn run(args: &AdaptArgs, manifest: &Path) -> Result<(), Failure> {
    let out_dir = args
        .out_dir
        .as_deref()
        .ok_or_else(|| Failure::Input(anyhow!("--batch needs --out-dir")))?;
    if !out_dir.is_dir() {
        return Err(Failure::Input(anyhow!(
            "--out-dir {}: the directory does not exist",
            out_dir.display()
        )));
    }
    let ext = match args.out.extension().and_then(|e| e.to_str()) {
        Some("obj") => "obj",
        _ => "glb",
    };
    let cases = cases(manifest, out_dir, ext)?;
    let model = load_model(args.model.as_deref())?;
    let bar = indicatif::ProgressBar::new(cases.len() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} {elapsed} eta {eta}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let t0 = std::time::Instant::now();
    let failures: Vec<(usize, PathBuf, String)> = cases
        .par_iter()
        .filter_map(|case| {
            let result = check_output(&case.out, MESH_EXTENSIONS)
                .and_then(|_| read_views(&case.views).map_err(|e| Failure::Input(anyhow!(e))))
                .and_then(|views| {
                    adapt_and_write(
                        &model,
                        &views,
                        &case.views,
                        &case.out,
                        args.stage.into(),
                        args.frame.into(),
                    )
                });
            bar.inc(1);
            result
                .err()
                .map(|f| (case.line, case.views.clone(), f.message()))
        })
        .collect();
    bar.finish_and_clear();
    let ok = cases.len() - failures.len();
    eprintln!(
        "{ok} of {} adapted in {:.2} s into {}",
        cases.len(),
        t0.elapsed().as_secs_f64(),
        out_dir.display()
    );
    if failures.is_empty() {
        return Ok(());
    }
    let mut failures = failures;
    failures.sort_by_key(|f| f.0);
    for (line, views, message) in &failures {
        eprintln!("  line {line} ({}): {message}", views.display());
    }
    Err(Failure::Input(anyhow!(
        "{} of {} cases failed",
        failures.len(),
        cases.len()
    )))
}
