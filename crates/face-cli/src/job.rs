//! One adaptation: load, adapt, write.
use std::path::Path;
use std::time::Instant;

use anyhow::anyhow;
use face_core::adapt::{AdaptOptions, Adaptation, Stage, adapt_with};
use face_core::io::definition::{LoadedModel, read_model};
use face_core::io::output::{Frame, MESH_EXTENSIONS, extension, shipped_head, write_mesh};
use face_core::io::report::Report;
use face_core::io::views::{ViewsFile, read_views};
use face_core::io::write::write_atomic;

use crate::{AdaptArgs, Failure};

/// The model named by `--model`, or the shipped head.
pub(crate) fn load_model(path: Option<&Path>) -> Result<LoadedModel, Failure> {
    let loaded = match path {
        Some(p) => read_model(p),
        None => shipped_head(),
    };
    loaded.map_err(|e| Failure::Input(anyhow!(e)))
}

pub(crate) fn run_single(args: &AdaptArgs) -> Result<(), Failure> {
    let t0 = Instant::now();
    let views_path = args
        .views
        .as_deref()
        .ok_or_else(|| Failure::Input(anyhow!("--views is required")))?;
    check_output(&args.out, MESH_EXTENSIONS)?;
    if let Some(r) = &args.report {
        check_output(r, &["json"])?;
    }
    let model = load_model(args.model.as_deref())?;
    let views = read_views(views_path).map_err(|e| Failure::Input(anyhow!(e)))?;
    let load_s = t0.elapsed().as_secs_f64();
    let outcome = adapt_and_write(
        &model,
        &views,
        views_path,
        &args.out,
        args.stage.into(),
        args.frame.into(),
    )?;
    for w in &outcome.adaptation.warnings {
        eprintln!("warning: {w}");
    }
    if let Some(report_path) = &args.report {
        let report = Report::new(
            &model.model,
            views.units,
            &outcome.adaptation,
            args.stage.into(),
            args.frame.into(),
            [load_s, outcome.write_s, t0.elapsed().as_secs_f64()],
        );
        let text = serde_json::to_string_pretty(&report)
            .map_err(|e| Failure::Internal(anyhow!(e)))?
            + "\n";
        write_atomic(report_path, text.as_bytes()).map_err(|e| Failure::Input(anyhow!(e)))?;
    }
    let a = &outcome.adaptation;
    eprintln!(
        "wrote {} ({} vertices): rigid rms {:.3} {u}, {} features, {:.1} ms",
        args.out.display(),
        a.vertices.len(),
        a.rigid.rms,
        a.points.len(),
        t0.elapsed().as_secs_f64() * 1e3,
        u = views.units.name()
    );
    Ok(())
}

/// The result of [`adapt_and_write`].
pub(crate) struct Outcome {
    pub(crate) adaptation: Adaptation,
    pub(crate) write_s: f64,
}

/// Fails early, before any work, when an output cannot be written or its
/// extension is not one of `allowed`.
pub(crate) fn check_output(path: &Path, allowed: &[&str]) -> Result<(), Failure> {
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    if !dir.is_dir() {
        return Err(Failure::Input(anyhow!(
            "{}: the output directory {} does not exist",
            path.display(),
            dir.display()
        )));
    }
    match extension(path) {
        Some(e) if allowed.contains(&e.as_str()) => Ok(()),
        _ => Err(Failure::Input(anyhow!(
            "{}: the file must end in .{}",
            path.display(),
            allowed.join(" or .")
        ))),
    }
}

pub(crate) fn adapt_and_write(
    model: &LoadedModel,
    views: &ViewsFile,
    views_path: &Path,
    out: &Path,
    stage: Stage,
    frame: Frame,
) -> Result<Outcome, Failure> {
    let options = AdaptOptions {
        stage,
        ..Default::default()
    };
    let adaptation = adapt_with(&model.model, &views.views, &options)
        .map_err(|e| Failure::Input(anyhow!("{}: {e}", views_path.display())))?;
    let t = Instant::now();
    write_mesh(
        &model.model.mesh,
        &adaptation,
        views.units,
        frame,
        &views_path.display().to_string(),
        out,
    )
    .map_err(|e| Failure::Input(anyhow!(e)))?;
    Ok(Outcome {
        adaptation,
        write_s: t.elapsed().as_secs_f64(),
    })
}
