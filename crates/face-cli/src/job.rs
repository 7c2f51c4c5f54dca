//! One adaptation: load, adapt, write.
use std::path::Path;
use std::time::Instant;

use anyhow::anyhow;
use face_core::adapt::{AdaptOptions, Adaptation, Stage, adapt_with};
use face_core::calibrate::EstimateOptions;
use face_core::io::definition::{LoadedModel, read_model};
use face_core::io::output::{Frame, MESH_EXTENSIONS, extension, shipped_head, write_mesh};
use face_core::io::report::Report;
use face_core::io::resolve::{Resolved, resolve};
use face_core::io::views::{CameraSpec, ViewsFile, read_views, views_json};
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
    if let Some(r) = &args.resolved_views {
        check_output(r, &["json"])?;
    }
    let outcome = adapt_and_write(
        &model,
        &views,
        views_path,
        &args.out,
        args.stage.into(),
        args.frame.into(),
    )?;
    if let Some(e) = &outcome.resolved.estimated {
        let est = &e.estimate;
        for (k, (name, c, (_, from))) in [
            ("front", &est.cameras[0], &e.guesses[0]),
            ("profile", &est.cameras[1], &e.guesses[1]),
        ]
        .into_iter()
        .enumerate()
        {
            if !est.seen[k] {
                eprintln!("{name} camera: not measured (no {name} points)");
                continue;
            }
            eprintln!(
                "estimated {name} camera: focal {:.0} +- {:.0} px (guess: {from}), {:.1} +- {:.1} {u} from the head, reprojection rms {:.1} px",
                c.focal_px,
                c.focal_sd_px,
                c.distance,
                c.distance_sd,
                c.rms_px,
                u = views.units.name()
            );
        }
        eprintln!("{}", est.summary());
        for w in &est.warnings {
            eprintln!("warning: {w}");
        }
    }
    for w in &outcome.adaptation.warnings {
        eprintln!("warning: {w}");
    }
    if let Some(path) = &args.resolved_views {
        let images = views
            .images
            .clone()
            .map(|i| i.map(|p| p.display().to_string()));
        let text = views_json(
            &CameraSpec::Calibrated(outcome.resolved.views.rig),
            views.units,
            views.side,
            [&views.points[0], &views.points[1]],
            views.sizes,
            [images[0].as_deref(), images[1].as_deref()],
        );
        write_atomic(path, text.as_bytes()).map_err(|e| Failure::Input(anyhow!(e)))?;
    }
    if let Some(report_path) = &args.report {
        let mut report = Report::new(
            &model.model,
            views.units,
            &outcome.adaptation,
            args.stage.into(),
            args.frame.into(),
            [load_s, outcome.write_s, t0.elapsed().as_secs_f64()],
        );
        if let Some(e) = &outcome.resolved.estimated {
            report = report.with_cameras(e);
        }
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
    pub(crate) resolved: Resolved,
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
    let resolved = resolve(
        views,
        &model.model,
        model.units,
        &EstimateOptions::default(),
    )
    .map_err(|e| Failure::Input(anyhow!("{}: camera estimate: {e}", views_path.display())))?;
    // Marks in one photo only: the depth is the estimate's head's.
    let options = AdaptOptions {
        stage,
        one_photo_head: resolved
            .estimated
            .as_ref()
            .and_then(|e| e.estimate.one_photo_head()),
        ..Default::default()
    };
    let adaptation = adapt_with(&model.model, &resolved.views, &options)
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
        resolved,
        adaptation,
        write_s: t.elapsed().as_secs_f64(),
    })
}
