//! One adaptation: load, adapt, write.
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::anyhow;
use face_core::adapt::{AdaptOptions, Adaptation, Stage, adapt_with};
use face_core::io::definition::{LoadedModel, parse_model, read_model};
use face_core::io::export::{glb_bytes, obj_text};
use face_core::io::views::{ViewsFile, read_views};
use face_core::io::write::write_atomic;
use nalgebra::Point3;

use crate::{AdaptArgs, Failure, FrameArg, StageArg};

const HEAD_TOML: &str = include_str!("../../../assets/ict-head/head.toml");
const HEAD_OBJ: &str = include_str!("../../../assets/ict-head/head.obj");

/// The model named by `--model`, or the shipped head.
pub(crate) fn load_model(path: Option<&Path>) -> Result<LoadedModel, Failure> {
    let loaded = match path {
        Some(p) => read_model(p),
        None => parse_model(HEAD_TOML, Path::new("<shipped head>/head.toml"), &|p| {
            face_core::io::obj::parse_obj(HEAD_OBJ, p)
        }),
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
        &model, &views, views_path, &args.out, args.stage, args.frame,
    )?;
    for w in &outcome.adaptation.warnings {
        eprintln!("warning: {w}");
    }
    if let Some(report_path) = &args.report {
        let report = crate::report::Report::new(
            &model,
            &views,
            &outcome.adaptation,
            args.stage,
            args.frame,
            load_s,
            outcome.write_s,
            t0.elapsed().as_secs_f64(),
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

/// The mesh outputs, by extension.
pub(crate) const MESH_EXTENSIONS: &[&str] = &["glb", "obj"];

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

fn extension(path: &Path) -> Option<String> {
    path.extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
}

pub(crate) fn adapt_and_write(
    model: &LoadedModel,
    views: &ViewsFile,
    views_path: &Path,
    out: &Path,
    stage: StageArg,
    frame: FrameArg,
) -> Result<Outcome, Failure> {
    let options = AdaptOptions {
        stage: if stage == StageArg::Rigid {
            Stage::Rigid
        } else {
            Stage::Full
        },
        ..Default::default()
    };
    let adaptation = adapt_with(&model.model, &views.views, &options)
        .map_err(|e| Failure::Input(anyhow!("{}: {e}", views_path.display())))?;
    let t = Instant::now();
    let positions: Vec<Point3<f64>> = match frame {
        FrameArg::Model => adaptation
            .vertices
            .iter()
            .map(|v| adaptation.to_model_frame(v))
            .collect(),
        FrameArg::World => adaptation.vertices.clone(),
    };
    let mesh = &model.model.mesh;
    let units = views.units;
    let write = |path: &Path, bytes: &[u8]| {
        write_atomic(path, bytes).map_err(|e| Failure::Input(anyhow!(e)))
    };
    if extension(out).as_deref() == Some("obj") {
        let mtl_path: PathBuf = out.with_extension("mtl");
        let mtl_name = mtl_path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let frame_text = match frame {
            FrameArg::Model => "model (x to the subject's left, y up, z out of the face)",
            FrameArg::World => "world: the rig of Sarris & Strintzis eq. (1) (y down)",
        };
        let comment = format!(
            "faceadapt {} adaptation of {}\nunits: {} (OBJ has no units field)\nframe: {frame_text}",
            version(),
            views_path.display(),
            units.name()
        );
        let (obj, mtl) = obj_text(mesh, &positions, &comment, &mtl_name);
        write(&mtl_path, mtl.as_bytes())?;
        write(out, obj.as_bytes())?;
    } else {
        let metres: Vec<Point3<f64>> = positions.iter().map(|p| p * units.metres()).collect();
        write(
            out,
            &glb_bytes(mesh, &metres, &format!("faceadapt {}", version())),
        )?;
    }
    Ok(Outcome {
        adaptation,
        write_s: t.elapsed().as_secs_f64(),
    })
}

fn version() -> &'static str {
    env!("CARGO_PKG_VERSION")
}
