//! `face-cli detect` and `face-cli adapt --front --profile`: the feature
//! points found in two photos (face_detect), as a views file of camera
//! `estimate` whose focal guesses come from the photos' EXIF at adapt time.
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::anyhow;
use face_core::camera::ProfileSide;
use face_core::io::definition::LoadedModel;
use face_core::io::exif::{focal_from_exif, focal_px_of_lens};
use face_core::io::views::{CameraSpec, EstimateSpec, Units, ViewsFile, views_json};
use face_detect::Found;
use nalgebra::Point2;
use serde::Serialize;

use crate::job::{check_output, load_model, refuse_overwriting_inputs, write_files};
use crate::{Failure, SideArg, shown};

#[derive(clap::Args)]
pub(crate) struct DetectArgs {
    /// The frontal photo (JPEG or PNG).
    #[arg(long)]
    pub(crate) front: PathBuf,
    /// The profile photo (JPEG or PNG).
    #[arg(long)]
    pub(crate) profile: PathBuf,
    /// The side of the face the profile shows (found from the photo when not given).
    #[arg(long, value_enum)]
    pub(crate) side: Option<SideArg>,
    /// The face-model/1 definition whose features are placed (default: the shipped head).
    #[arg(long)]
    pub(crate) model: Option<PathBuf>,
    /// The views file to write (face-views/1).
    #[arg(long, default_value = "views.json")]
    pub(crate) out: PathBuf,
    /// A JSON report: each point's confidence and expected error.
    #[arg(long)]
    pub(crate) report: Option<PathBuf>,
}

/// What was found, for the report.
#[derive(Serialize)]
pub(crate) struct DetectReport {
    format: &'static str,
    front: ViewReport,
    profile: ViewReport,
    pub(crate) warnings: Vec<String>,
}

#[derive(Serialize)]
struct ViewReport {
    image: String,
    size_px: [u32; 2],
    /// How the points were found.
    method: &'static str,
    points: BTreeMap<String, Found>,
}

/// The views and the report of the points found in `front` and `profile`.
pub(crate) fn detect(
    model: &LoadedModel,
    front: &Path,
    profile: &Path,
    side: Option<ProfileSide>,
) -> Result<(ViewsFile, DetectReport), Failure> {
    let input = |e: String| Failure::Input(anyhow!(e));
    let read = |p: &Path| {
        face_detect::photo::read_photo(p).map(|i| image::DynamicImage::from(i).to_rgb8())
    };
    let (front_img, profile_img) = (read(front).map_err(input)?, read(profile).map_err(input)?);
    let sizes = [front_img.dimensions(), profile_img.dimensions()].map(|(w, h)| [w, h]);
    let found = face_detect::front(front_img)
        .map_err(|e| Failure::Input(anyhow!("{}: {e}", front.display())))?;
    let focal = focal_from_exif(profile, sizes[1])
        .map_or_else(|| focal_px_of_lens(43.267, sizes[1]), |f| f.focal_px);
    let head = &model.model.mesh.positions;
    let side_found = face_detect::profile(
        profile_img,
        &model.model,
        head,
        focal,
        side,
        model.is_shipped_head(),
    )
    .map_err(|e| {
        // Quoted where a shell would split it.
        let arg = |p: &Path| {
            let s = p.display().to_string();
            if s.contains(char::is_whitespace) {
                format!("'{s}'")
            } else {
                s
            }
        };
        Failure::Input(anyhow!(
            "{}: {e} (face-app {} {} opens both photos to place the side photo's points by hand)",
            profile.display(),
            arg(front),
            arg(profile)
        ))
    })?;
    let mut warnings: Vec<String> = found
        .warnings
        .iter()
        .map(|w| format!("{}: {w}", front.display()))
        .collect();
    let keep = |points: &BTreeMap<String, Found>| -> BTreeMap<String, Found> {
        points
            .iter()
            .filter(|(n, _)| model.model.features.iter().any(|f| &f.name == *n))
            .map(|(n, p)| (n.clone(), *p))
            .collect()
    };
    let (front_points, profile_points) = (keep(&found.points), keep(&side_found.points));
    if side_found.landmarks.is_empty() && model.is_shipped_head() {
        warnings.push(format!(
            "{}: no ear found (hair over it, or flat light?): the profile's points off its midline are laid out as for a photo taken square from the side, so check them and the angle between the views",
            profile.display()
        ));
    }
    let weak: Vec<&str> = front_points
        .iter()
        .filter(|(_, p)| p.confidence < 0.3)
        .map(|(n, _)| n.as_str())
        .collect();
    if !weak.is_empty() {
        warnings.push(format!("low confidence, check these: {}", weak.join(", ")));
    }
    let absolute = |p: &Path| std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    let pixels = |m: &BTreeMap<String, Found>| -> BTreeMap<String, Point2<f64>> {
        m.iter().map(|(n, p)| (n.clone(), p.at)).collect()
    };
    let views = ViewsFile {
        camera: CameraSpec::Estimate(EstimateSpec {
            focal_px: [None, None],
            locked: [false, false],
            known_length: None,
        }),
        points: [pixels(&front_points), pixels(&profile_points)],
        // The estimate weighs each found point by its measured error.
        point_sd: [&front_points, &profile_points]
            .map(|m| m.iter().map(|(n, p)| (n.clone(), p.sd_px())).collect()),
        units: Units::Cm,
        side: side_found.side,
        images: [Some(absolute(front)), Some(absolute(profile))],
        sizes: sizes.map(Some),
        pts: [None, None],
        // Tied to the shipped head's vertices: of no use to another model.
        landmarks: if model.is_shipped_head() {
            [found.landmarks.clone(), side_found.landmarks.clone()]
        } else {
            Default::default()
        },
    };
    let report = DetectReport {
        format: "faceadapt-detect/1",
        front: ViewReport {
            image: front.display().to_string(),
            size_px: sizes[0],
            method: "MediaPipe face detector and 468 landmarks, mapped by the measured table",
            points: front_points,
        },
        profile: ViewReport {
            image: profile.display().to_string(),
            size_px: sizes[1],
            method: "the silhouette: nose tip and chin anchor the generic head's layout, the ear turns it, midline points on the outline",
            points: profile_points,
        },
        warnings: std::mem::take(&mut warnings),
    };
    Ok((views, report))
}

/// " and the ear" where `views` hold the profile's ear, for the lines that
/// count what was found.
pub(crate) fn and_the_ear(views: &ViewsFile) -> &'static str {
    if views.landmarks[1].is_empty() {
        ""
    } else {
        " and the ear"
    }
}

/// `face-cli detect`.
pub(crate) fn run(args: &DetectArgs) -> Result<(), Failure> {
    check_output(&args.out, &["json"])?;
    if let Some(r) = &args.report {
        check_output(r, &["json"])?;
    }
    let model = load_model(args.model.as_deref())?;
    let mut outputs = vec![("--out".to_string(), args.out.clone())];
    outputs.extend(
        args.report
            .iter()
            .map(|p| ("--report".to_string(), p.clone())),
    );
    let inputs = [
        ("--front".to_string(), args.front.clone()),
        ("--profile".to_string(), args.profile.clone()),
    ];
    refuse_overwriting_inputs(&outputs, &inputs)?;
    let (views, report) = detect(
        &model,
        &args.front,
        &args.profile,
        args.side.map(Into::into),
    )?;
    for w in &report.warnings {
        eprintln!("warning: {}", shown(w));
    }
    // Photos are named relative to the views file where they can be.
    let dir = std::path::absolute(&args.out)
        .ok()
        .and_then(|p| p.parent().map(Path::to_path_buf));
    let named = |p: &Option<PathBuf>| -> Option<String> {
        let p = p.as_ref()?;
        let relative = dir.as_ref().and_then(|d| p.strip_prefix(d).ok());
        Some(relative.unwrap_or(p).display().to_string())
    };
    let text = views_json(
        &views.camera,
        views.units,
        views.side,
        views.marks(),
        views.sizes,
        [
            named(&views.images[0]).as_deref(),
            named(&views.images[1]).as_deref(),
        ],
    );
    let mut files = vec![(args.out.clone(), text.into_bytes())];
    if let Some(path) = &args.report {
        let text = serde_json::to_string_pretty(&report)
            .map_err(|e| Failure::Internal(anyhow!(e)))?
            + "\n";
        files.push((path.clone(), text.into_bytes()));
    }
    write_files(&files)?;
    eprintln!(
        "wrote {}: {} frontal and {} profile points, {} frontal landmarks{} (the profile shows the {} side)",
        args.out.display(),
        views.points[0].len(),
        views.points[1].len(),
        views.landmarks[0].len(),
        and_the_ear(&views),
        match views.side {
            ProfileSide::Right => "right",
            ProfileSide::Left => "left",
        }
    );
    Ok(())
}
