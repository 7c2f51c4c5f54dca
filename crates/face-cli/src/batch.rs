//! `--batch`: many views files, all cores, one summary.
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use anyhow::anyhow;
use face_core::io::IoError;
use face_core::io::definition::LoadedModel;
use face_core::io::quoted;
use face_core::io::read::{TEXT_LIMIT, read_text, read_text_from};
use rayon::prelude::*;
use serde::Deserialize;

use face_core::io::output::{Attached, MESH_EXTENSIONS, mesh_files};

use crate::job::{
    adapt_views, check_output, inputs, load_model, load_views, mesh_outputs,
    refuse_overwriting_inputs, write_files,
};
use crate::{AdaptArgs, Failure, shown};

#[derive(Deserialize)]
#[serde(untagged)]
enum Line {
    Path(String),
    Entry(Entry),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Entry {
    views: String,
    name: Option<String>,
}

struct Case {
    line: usize,
    views: PathBuf,
    out: PathBuf,
}

/// The manifest's text: the file, or standard input for `-` (whose
/// relative paths then start from the working directory).
fn manifest_text(manifest: &Path) -> Result<(String, PathBuf), Failure> {
    if manifest == Path::new("-") {
        let text = read_text_from(std::io::stdin(), Path::new("standard input"), TEXT_LIMIT)
            .map_err(|e| Failure::Input(anyhow!(e)))?;
        return Ok((text, PathBuf::from(".")));
    }
    let text = read_text(manifest, TEXT_LIMIT).map_err(|e| match e {
        IoError::Parse { ref message, .. } if message.contains("not a regular file") => {
            Failure::Input(anyhow!("{e} (give --batch - to read standard input)"))
        }
        e => Failure::Input(anyhow!(e)),
    })?;
    let base = manifest
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    Ok((text, base.to_path_buf()))
}

/// An output name as a path inside the output directory (`.` and `..`
/// resolved), or why it is none.
fn inside(name: &str) -> Result<PathBuf, &'static str> {
    if name.chars().any(char::is_control) {
        return Err("holds a control character");
    }
    if name.starts_with(['/', '\\']) || Path::new(name).is_absolute() {
        return Err("is absolute; names are relative to --out-dir");
    }
    let mut parts: Vec<&str> = Vec::new();
    for part in name.split(['/', '\\']) {
        match part {
            "" | "." => {}
            ".." => {
                parts.pop().ok_or("leads out of --out-dir")?;
            }
            p => parts.push(p),
        }
    }
    if parts.is_empty() {
        return Err("names no file");
    }
    Ok(parts.iter().collect())
}

fn cases(manifest: &Path, out_dir: &Path, ext: &str) -> Result<Vec<Case>, Failure> {
    let (text, base) = manifest_text(manifest)?;
    let source = if manifest == Path::new("-") {
        "standard input".to_string()
    } else {
        manifest.display().to_string()
    };
    // Names compared as the file system may: `x`, `./x` and `X` are one.
    let mut names = BTreeSet::new();
    let mut out = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let raw = raw.trim();
        if raw.is_empty() {
            continue;
        }
        let bad = |m: String| Failure::Input(anyhow!("{source}:{}: {m}", i + 1));
        let line: Line = serde_json::from_str(raw)
            .map_err(|e| bad(format!("expected a JSON string or {{\"views\": ...}}: {e}")))?;
        let (views, name) = match line {
            Line::Path(p) => (p, None),
            Line::Entry(Entry { views, name }) => (views, name),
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
        let file =
            inside(&name).map_err(|why| bad(format!("the output name {} {why}", quoted(&name))))?;
        if !names.insert(file.to_string_lossy().to_lowercase()) {
            return Err(bad(format!(
                "the output name {} is used twice (give each line a \"name\"; names differing only in case are one file on some systems)",
                quoted(&name)
            )));
        }
        out.push(Case {
            line: i + 1,
            views,
            out: out_dir.join(format!("{}.{ext}", file.display())),
        });
    }
    if out.is_empty() {
        return Err(Failure::Input(anyhow!(
            "{source}: the manifest lists no views files"
        )));
    }
    Ok(out)
}

/// One case: load, check, adapt, write.
fn run_case(
    args: &AdaptArgs,
    model: &LoadedModel,
    manifest: &Path,
    out_dir: &Path,
    case: &Case,
) -> Result<Vec<String>, Failure> {
    check_output(&case.out, MESH_EXTENSIONS)?;
    // The name stays inside --out-dir in text; a link inside it must not
    // lead out either.
    let real = |p: &Path| std::fs::canonicalize(p).ok();
    let dir = case.out.parent().unwrap_or(out_dir);
    if let (Some(top), Some(dir)) = (real(out_dir), real(dir))
        && !dir.starts_with(&top)
    {
        return Err(Failure::Input(anyhow!(
            "{}: the folder leads out of --out-dir (to {}): refusing to write there",
            case.out.display(),
            dir.display()
        )));
    }
    let (views, warnings) = load_views(model, &case.views)?;
    let mut inputs = inputs(args.model.as_deref(), model, &case.views, &views);
    inputs.push(("the manifest".into(), manifest.to_path_buf()));
    let texture_format = (!args.no_texture).then(|| args.texture_format.into());
    refuse_overwriting_inputs(
        &mesh_outputs("the output", &case.out, texture_format),
        &inputs,
    )?;
    let (resolved, adaptation) = adapt_views(model, &views, &case.views, args.stage.into())?;
    let mut warnings = warnings;
    let encoded = match texture_format {
        Some(format) => {
            let (made, more) =
                crate::texture::make(model, &views, &resolved, &adaptation, args.texture_size)?;
            warnings.extend(more);
            made.map(|m| m.texture.encoded(format))
        }
        None => None,
    };
    let (expressions, more) =
        crate::expressions::make(args, model, &adaptation, views.units, &case.out)?;
    warnings.extend(more);
    let files = mesh_files(
        &model.model.mesh,
        &adaptation,
        views.units,
        args.frame.into(),
        &case.views.display().to_string(),
        &case.out,
        Attached {
            texture: encoded.as_ref(),
            expressions: expressions.as_ref().map(|e| &e.carried),
        },
    );
    write_files(&files)?;
    Ok(warnings)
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
    let ext = args.format.extension();
    let cases = cases(manifest, out_dir, ext)?;
    let model = load_model(args.model.as_deref())?;
    let bar = indicatif::ProgressBar::new(cases.len() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} {elapsed} eta {eta}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let t0 = std::time::Instant::now();
    let results: Vec<(usize, PathBuf, Result<Vec<String>, String>)> = cases
        .par_iter()
        .map(|case| {
            let result = run_case(args, &model, manifest, out_dir, case).map_err(|f| f.message());
            bar.inc(1);
            (case.line, case.views.clone(), result)
        })
        .collect();
    bar.finish_and_clear();
    for (line, views, result) in &results {
        for w in result.as_ref().map_or(&[][..], |w| &w[..]) {
            eprintln!(
                "  line {line} ({}): warning: {}",
                shown(&views.display().to_string()),
                shown(w)
            );
        }
    }
    let mut failures: Vec<(usize, &PathBuf, &String)> = results
        .iter()
        .filter_map(|(line, views, r)| Some((*line, views, r.as_ref().err()?)))
        .collect();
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
    failures.sort_by_key(|f| f.0);
    for (line, views, message) in &failures {
        eprintln!(
            "  line {line} ({}): {message}",
            shown(&views.display().to_string())
        );
    }
    Err(Failure::Input(anyhow!(
        "{} of {} cases failed",
        failures.len(),
        cases.len()
    )))
}
