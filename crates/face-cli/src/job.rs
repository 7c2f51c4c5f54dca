//! One adaptation: load, adapt, write.
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::anyhow;
use face_core::adapt::{AdaptOptions, Adaptation, Stage, adapt_with};
use face_core::calibrate::EstimateOptions;
use face_core::io::definition::{LoadedModel, read_model};
use face_core::io::output::{Attached, MESH_EXTENSIONS, extension, mesh_files, shipped_head};
use face_core::io::report::Report;
use face_core::io::resolve::{Resolved, resolve};
use face_core::io::views::{CameraSpec, ViewsFile, read_views, views_json};
use face_core::io::write::write_all_atomic;
use face_core::texture::ImageFormat;

use crate::{AdaptArgs, Failure, shown};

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
    check_output(&args.out, MESH_EXTENSIONS)?;
    if let Some(r) = &args.report {
        check_output(r, &["json"])?;
    }
    if let Some(r) = &args.resolved_views {
        check_output(r, &["json"])?;
    }
    let model = load_model(args.model.as_deref())?;
    // The views: a file, or the points found in two photos (named, in
    // messages and the mesh's notes, by the frontal photo).
    let (views, input_warnings, views_path) = match (&args.views, &args.front, &args.profile) {
        (Some(path), _, _) => {
            let (views, warnings) = load_views(&model, path)?;
            (views, warnings, path.clone())
        }
        (None, Some(front), Some(profile)) => {
            let (views, report) =
                crate::detect::detect(&model, front, profile, args.side.map(Into::into))?;
            let found = [&views.points[0], &views.points[1]].map(|p| p.len());
            eprintln!(
                "found {} frontal and {} profile points, {} frontal landmarks{} (face-cli detect writes them for checking)",
                found[0],
                found[1],
                views.landmarks[0].len(),
                crate::detect::and_the_ear(&views)
            );
            (views, report.warnings, front.clone())
        }
        _ => {
            return Err(Failure::Input(anyhow!(
                "--views, or --front and --profile, is required"
            )));
        }
    };
    let views_path = views_path.as_path();
    let texture_format = (!args.no_texture).then(|| args.texture_format.into());
    let mut outputs = mesh_outputs("--out", &args.out, texture_format);
    outputs.extend(
        args.texture_sources
            .iter()
            .map(|p| ("--texture-sources".to_string(), p.clone())),
    );
    outputs.extend(
        args.report
            .iter()
            .map(|p| ("--report".to_string(), p.clone())),
    );
    outputs.extend(
        args.resolved_views
            .iter()
            .map(|p| ("--resolved-views".to_string(), p.clone())),
    );
    refuse_overwriting_inputs(
        &outputs,
        &inputs(args.model.as_deref(), &model, views_path, &views),
    )?;
    let load_s = t0.elapsed().as_secs_f64();
    for w in &input_warnings {
        eprintln!("warning: {}", shown(&w.to_string()));
    }
    let (resolved, adaptation) = adapt_views(&model, &views, views_path, args.stage.into())?;
    if let Some(e) = &resolved.estimated {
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
            eprintln!("warning: {}", shown(&w.to_string()));
        }
    }
    for w in &adaptation.warnings {
        eprintln!("warning: {}", shown(&w.to_string()));
    }
    // Every output is made first, then all are written together.
    let t = Instant::now();
    let made = match texture_format {
        Some(_) => {
            let (made, warnings) =
                crate::texture::make(&model, &views, &resolved, &adaptation, args.texture_size)?;
            for w in &warnings {
                eprintln!("warning: {w}");
            }
            made
        }
        None => None,
    };
    if args.texture_sources.is_some() && made.is_none() {
        return Err(Failure::Input(anyhow!(
            "--texture-sources: no texture was made (the views name no photos, or --no-texture)"
        )));
    }
    let encoded = made
        .as_ref()
        .zip(texture_format)
        .map(|(m, format)| m.texture.encoded(format));
    if let Some(m) = &made {
        let s = &m.texture.shares;
        let seen: Vec<String> = m
            .photos
            .iter()
            .zip(&s.photos)
            .map(|(name, share)| format!("{:.0} % from the {name} photo", share * 100.0))
            .collect();
        eprintln!(
            "texture {0} x {0}: {1}, {2:.0} % mirrored, {3:.0} % filled ({4:.0} ms)",
            m.texture.image.width(),
            seen.join(", "),
            s.mirrored * 100.0,
            s.filled * 100.0,
            m.seconds * 1e3
        );
    }
    let (expressions, warnings) =
        crate::expressions::make(args, &model, &adaptation, views.units, &args.out)?;
    for w in &warnings {
        eprintln!("warning: {w}");
    }
    let mut files = mesh_files(
        &model.model.mesh,
        &adaptation,
        views.units,
        args.frame.into(),
        &views_path.display().to_string(),
        &args.out,
        Attached {
            texture: encoded.as_ref(),
            expressions: expressions.as_ref().map(|e| &e.carried),
        },
    );
    if let (Some(path), Some(m)) = (&args.texture_sources, &made) {
        files.push((
            path.clone(),
            face_core::texture::encode(&m.texture.source_image(), ImageFormat::Png),
        ));
    }
    if let Some(path) = &args.resolved_views {
        let images = views
            .images
            .clone()
            .map(|i| i.map(|p| p.display().to_string()));
        let text = views_json(
            &CameraSpec::Calibrated(resolved.views.rig),
            views.units,
            views.side,
            views.marks(),
            views.sizes,
            [images[0].as_deref(), images[1].as_deref()],
        );
        files.push((path.clone(), text.into_bytes()));
    }
    if let Some(report_path) = &args.report {
        let mut report = Report::new(
            &model.model,
            views.units,
            &adaptation,
            args.stage.into(),
            args.frame.into(),
            [
                load_s,
                t.elapsed().as_secs_f64(),
                t0.elapsed().as_secs_f64(),
            ],
        )
        .with_input_warnings(&input_warnings);
        if let Some(e) = &resolved.estimated {
            report = report.with_cameras(e);
        }
        if let Some(m) = &made {
            report = report.with_texture(&m.texture, m.photos.clone(), m.seconds);
        }
        if let Some(e) = &expressions {
            report = report.with_expressions(&e.carried, e.how, e.seconds);
        }
        let text = serde_json::to_string_pretty(&report)
            .map_err(|e| Failure::Internal(anyhow!(e)))?
            + "\n";
        files.push((report_path.clone(), text.into_bytes()));
    }
    write_files(&files)?;
    eprintln!(
        "wrote {} ({} vertices): rigid rms {:.3} {u}, {} features, {:.1} ms",
        args.out.display(),
        adaptation.vertices.len(),
        adaptation.rigid.rms,
        adaptation.points.len(),
        t0.elapsed().as_secs_f64() * 1e3,
        u = views.units.name()
    );
    Ok(())
}

/// The views file, its marks of features the model lacks dropped (with the
/// warnings that say so).
pub(crate) fn load_views(
    model: &LoadedModel,
    path: &Path,
) -> Result<(ViewsFile, Vec<String>), Failure> {
    let mut views = read_views(path).map_err(|e| Failure::Input(anyhow!(e)))?;
    let mut warnings = views
        .keep_features_of(&model.model, path)
        .map_err(|e| Failure::Input(anyhow!(e)))?;
    if !model.is_shipped_head() && views.landmarks.iter().any(|l| !l.is_empty()) {
        warnings.push(views.drop_landmarks(path, "the model is another"));
    }
    warnings.extend(views.drop_landmarks_near_own(&model.model, path));
    Ok((views, warnings))
}

/// What a run reads: the views file and what it names, the model's files.
pub(crate) fn inputs(
    definition: Option<&Path>,
    model: &LoadedModel,
    views_path: &Path,
    views: &ViewsFile,
) -> Vec<(String, PathBuf)> {
    let mut inputs = vec![("the views file".to_string(), views_path.to_path_buf())];
    for (k, view) in ["front", "profile"].into_iter().enumerate() {
        if let Some(p) = &views.images[k] {
            inputs.push((format!("the {view} photo"), p.clone()));
        }
        if let Some(p) = &views.pts[k] {
            inputs.push((format!("the {view} .pts file"), p.clone()));
        }
    }
    if let Some(d) = definition {
        inputs.push(("the model definition".into(), d.to_path_buf()));
        inputs.push(("the model's mesh".into(), model.mesh_path.clone()));
        if let Some(m) = &model.modes_path {
            inputs.push(("the model's modes".into(), m.clone()));
        }
        if let Some(e) = &model.expressions_path {
            inputs.push(("the model's expressions".into(), e.clone()));
        }
    }
    inputs
}

/// The files a mesh output `out` (given as `flag`) writes, with a texture
/// of `texture` format where one may be made.
pub(crate) fn mesh_outputs(
    flag: &str,
    out: &Path,
    texture: Option<ImageFormat>,
) -> Vec<(String, PathBuf)> {
    let mut outputs = vec![(flag.to_string(), out.to_path_buf())];
    if extension(out).as_deref() == Some("obj") {
        outputs.push((format!("{flag}'s material file"), out.with_extension("mtl")));
        if let Some(format) = texture {
            outputs.push((
                format!("{flag}'s texture"),
                out.with_extension(format.extension()),
            ));
        }
    }
    outputs
}

/// Refuses a run where an output would replace an input, or two outputs
/// the same file (paths compared after resolving links and `..`).
pub(crate) fn refuse_overwriting_inputs(
    outputs: &[(String, PathBuf)],
    inputs: &[(String, PathBuf)],
) -> Result<(), Failure> {
    let canonical = |p: &Path| -> Option<PathBuf> {
        std::fs::canonicalize(p).ok().or_else(|| {
            let dir = p
                .parent()
                .filter(|d| !d.as_os_str().is_empty())
                .unwrap_or(Path::new("."));
            Some(std::fs::canonicalize(dir).ok()?.join(p.file_name()?))
        })
    };
    let inputs: Vec<_> = inputs
        .iter()
        .filter_map(|(what, p)| Some((what, p, canonical(p)?)))
        .collect();
    let mut seen: Vec<(&String, &PathBuf, PathBuf)> = Vec::new();
    for (flag, out) in outputs {
        let Some(c) = canonical(out) else { continue };
        if let Some((what, p, _)) = inputs.iter().find(|i| i.2 == c) {
            return Err(Failure::Input(anyhow!(
                "{flag} {} is {what} ({}): refusing to overwrite an input",
                out.display(),
                p.display()
            )));
        }
        if let Some((other, _, _)) = seen.iter().find(|s| s.2 == c) {
            return Err(Failure::Input(anyhow!(
                "{flag} {} is also {other}: each output needs a file of its own",
                out.display()
            )));
        }
        seen.push((flag, out, c));
    }
    Ok(())
}

/// Writes all `files` or none.
pub(crate) fn write_files(files: &[(PathBuf, Vec<u8>)]) -> Result<(), Failure> {
    let files: Vec<(&Path, &[u8])> = files.iter().map(|(p, b)| (p.as_path(), &b[..])).collect();
    write_all_atomic(&files).map_err(|e| Failure::Input(anyhow!(e)))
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

/// The cameras of `views` and the adaptation on them.
pub(crate) fn adapt_views(
    model: &LoadedModel,
    views: &ViewsFile,
    views_path: &Path,
    stage: Stage,
) -> Result<(Resolved, Adaptation), Failure> {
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
    Ok((resolved, adaptation))
}
