//! Derives the shipped assets from the ICT-FaceKit data (MIT licence) in
//! `../shared/data/ict-facekit`:
//!
//! - `assets/ict-head/head.obj`: the neutral head, face and head-and-neck
//!   surface (vertices 0..=11247), UVs kept, in cm;
//! - `assets/ict-head/head.toml`: its `face-model/1` definition (feature
//!   nodes, face parts by vertex ranges from the default layout);
//! - `assets/ict-head/identity.modes`: the first identity modes, quantised
//!   (`face-modes/1`), for the identity prior;
//! - `assets/ict-head/expressions.modes`: the 53 expression shapes,
//!   quantised the same way, named in `head.toml` as ARKit's blendshapes;
//! - `assets/ict-head/head.prepared`: its border weights, prepared
//!   (`face-prepared/1`), so that a run need not solve for them;
//! - `assets/ict-head/LICENSE-ICT-FaceKit.txt`: the upstream notice;
//! - `assets/vocabulary.toml`: the feature vocabulary;
//! - `assets/mediapipe/`: MediaPipe's face detector and 468-point landmark
//!   models with their licence (Apache-2.0), copied unchanged from
//!   `../shared/data/mediapipe` (also alone: `cargo run -p xtask -- mediapipe`);
//! - `assets/examples/person-1/views.json`: a synthetic person photographed
//!   by the paper's rig (seed 1, f 2400 px, b 100 cm, 0.5 px noise), for the
//!   README's first command, with `front.jpg` and `profile.jpg`: renders of
//!   that person's true head through the two cameras (for the app);
//! - `assets/examples/phone-1/`: another synthetic person taken by two
//!   phone cameras ([`face_core::synthetic::phone_scene`], seed 1: lenses,
//!   distances, a side photo 80-100 degrees from the front), its views file of camera
//!   `estimate` with a known length (the outer eye corners' true distance
//!   to a millimetre, as a tape measure gives it) and no focal guess, and
//!   its two photos, whose EXIF holds each lens's 35 mm equivalent: what a
//!   phone user has.
//!
//! `cargo run -p xtask -- assets` (from the repository root).
mod heads;
mod landmarks;
mod people;

use std::fmt::Write as _;
use std::path::Path;

use face_core::calibrate::KnownLength;
use face_core::io::export::obj_text;
use face_core::io::ict::{IctData, locate};
use face_core::io::views::{CameraSpec, EstimateSpec, Marks, PairCamera, Units, views_json};
use face_core::io::write::write_atomic;
use face_core::layout::layout_parts;
use face_core::model::Side;
use face_core::synthetic::{
    DEFAULT_LAYOUT, PhoneParams, Rng, SHIPPED_MODES, SceneParams, ict_part_specs, phone_scene,
    random_scene,
};

/// What each feature marks, for the vocabulary.
const MEANING: &[(&str, &str)] = &[
    ("head_top", "vertex: highest point of the skull"),
    (
        "head_back",
        "most posterior point of the skull (profile only)",
    ),
    ("glabella", "between the eyebrows, above the nose bridge"),
    (
        "nasion",
        "deepest point of the nose bridge, at the level of the eyes (iBUG 27)",
    ),
    (
        "nose_tip",
        "pronasale, the most forward point of the nose (iBUG 30)",
    ),
    (
        "subnasale",
        "where the nose meets the upper lip, at the midline (iBUG 33)",
    ),
    (
        "lip_upper",
        "upper edge of the upper lip at the midline (iBUG 51)",
    ),
    (
        "lip_lower",
        "lower edge of the lower lip at the midline (iBUG 57)",
    ),
    ("chin", "menton, the lowest point of the chin (iBUG 8)"),
    ("brow_outer", "outer end of the eyebrow (iBUG 17 / 26)"),
    (
        "brow_mid",
        "top of the eyebrow's arch, about its middle (iBUG 19 / 24)",
    ),
    ("brow_inner", "inner end of the eyebrow (iBUG 21 / 22)"),
    ("eye_outer", "outer eye corner (iBUG 36 / 45)"),
    (
        "eye_upper",
        "edge of the upper eyelid a quarter of the way from the outer to the inner corner, not above the pupil (iBUG 37 / 44)",
    ),
    ("eye_inner", "inner eye corner (iBUG 39 / 42)"),
    (
        "eye_lower",
        "edge of the lower eyelid a quarter of the way from the outer to the inner corner, not below the pupil (iBUG 41 / 46)",
    ),
    (
        "nose_alar",
        "outer end of the nostril's base, where the nostril wing meets the lip, not the widest point of the wing (iBUG 31 / 35)",
    ),
    ("mouth", "mouth corner (iBUG 48 / 54)"),
    (
        "cheek",
        "face outline in the frontal photo, level with the base of the nose (iBUG 2 / 14)",
    ),
    (
        "jaw_angle",
        "gonion, the angle of the jaw, about level with the mouth",
    ),
    ("jaw_mid", "jaw line halfway between the angle and the chin"),
];

fn meaning(name: &str) -> &'static str {
    let generic: String = name
        .split('_')
        .filter(|t| *t != "r" && *t != "l")
        .collect::<Vec<_>>()
        .join("_");
    MEANING
        .iter()
        .find(|(n, _)| *n == name || *n == generic)
        .map_or("", |(_, m)| m)
}

fn side_name(side: Side) -> &'static str {
    match side {
        Side::Mid => "mid",
        Side::Right => "r",
        Side::Left => "l",
    }
}

fn ranges(vertices: &[u32]) -> String {
    let mut out = Vec::new();
    let mut i = 0;
    while i < vertices.len() {
        let mut j = i;
        while j + 1 < vertices.len() && vertices[j + 1] == vertices[j] + 1 {
            j += 1;
        }
        out.push(if i == j {
            vertices[i].to_string()
        } else {
            format!("[{}, {}]", vertices[i], vertices[j])
        });
        i = j + 1;
    }
    out.join(", ")
}

/// MediaPipe's face detector and landmark models, copied unchanged from
/// `../shared/data/mediapipe` (Apache-2.0, the wheel's own licence beside
/// them) into `assets/mediapipe/`.
fn mediapipe() -> Result<(), String> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let from = root.join("../shared/data/mediapipe");
    let to = root.join("assets/mediapipe");
    std::fs::create_dir_all(&to).map_err(|e| e.to_string())?;
    for name in [
        "face_detection_short_range.tflite",
        "face_landmark.tflite",
        "LICENSE",
    ] {
        let bytes = std::fs::read(from.join(name))
            .map_err(|e| format!("{}: {e}", from.join(name).display()))?;
        write_atomic(&to.join(name), &bytes).map_err(|e| e.to_string())?;
    }
    Ok(())
}

fn main() {
    if let Err(e) = run() {
        eprintln!("xtask: {e}");
        std::process::exit(1);
    }
}

fn run() -> Result<(), String> {
    let task = std::env::args().nth(1).unwrap_or_default();
    match task.as_str() {
        "assets" => {}
        "mediapipe" => return mediapipe(),
        "landmarks" => return landmarks::run(),
        "heads" => return heads::run(),
        _ => {
            return Err(
                "usage: cargo run -p xtask -- assets | mediapipe | landmarks | heads".into(),
            );
        }
    }
    mediapipe()?;
    let dir = locate().ok_or("../shared/data/ict-facekit not found (set FACEADAPT_ICT_DIR)")?;
    let data = IctData::load(&dir).map_err(|e| e.to_string())?;
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let head_dir = root.join("assets/ict-head");
    std::fs::create_dir_all(&head_dir).map_err(|e| e.to_string())?;
    let licence = std::fs::read_to_string(dir.join("LICENSE")).map_err(|e| e.to_string())?;
    let write =
        |path: &Path, text: &str| write_atomic(path, text.as_bytes()).map_err(|e| e.to_string());

    let notice = format!(
        "faceadapt generic head, derived by `cargo run -p xtask -- assets` from the ICT-FaceKit\n\
         light face model (generic_neutral_mesh.obj, vertices 0..=11247: face, head and neck).\n\
         Units: cm. Axes: x towards the subject's left, y up, z out of the face.\n\n{licence}"
    );
    let (obj, mtl) = obj_text(&data.neutral, &data.neutral.positions, &notice, "head.mtl");
    write(&head_dir.join("head.obj"), &obj)?;
    write(&head_dir.join("head.mtl"), &mtl)?;
    write(&head_dir.join("LICENSE-ICT-FaceKit.txt"), &licence)?;

    let features = data.model_features();
    let specs = ict_part_specs();
    let parts = layout_parts(&data.neutral, &features, &specs, DEFAULT_LAYOUT);
    let mut toml = String::new();
    let _ = writeln!(
        toml,
        "# The generic head shipped with faceadapt, format face-model/1 (docs/formats.md)."
    );
    let _ = writeln!(
        toml,
        "# Made by `cargo run -p xtask -- assets` from ICT-FaceKit (MIT, see LICENSE-ICT-FaceKit.txt)."
    );
    let _ = writeln!(
        toml,
        "# Parts reach 1 cm (along the mesh) around their feature nodes: measured best"
    );
    let _ = writeln!(
        toml,
        "# (docs/accuracy.md). Every other vertex is a border node that follows them."
    );
    let _ = writeln!(
        toml,
        "format = \"face-model/1\"\nmesh = \"head.obj\"\nunits = \"cm\""
    );
    let _ = writeln!(
        toml,
        "# The identity prior: the first {SHIPPED_MODES} ICT-FaceKit identity modes (docs/accuracy.md),\n\
         # face-modes/1 (docs/formats.md)\nmodes = \"identity.modes\"\n"
    );
    let _ = writeln!(
        toml,
        "# The expressions: ICT-FaceKit's {} expression shapes, offsets from this head (face-modes/1),\n\
         # named as ARKit's blendshapes, in the file's order\n[expressions]\nfile = \"expressions.modes\"\nnames = [{}]\n\n[features]",
        data.expression_names.len(),
        data.expression_names
            .iter()
            .map(|n| format!("\"{n}\""))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let _ = writeln!(
        toml,
        "# name = {{ vertex = index into head.obj's v lines (0-based), side = mid | r | l (the subject's own),\n# seen_in = the views it can be seen in where not both }}"
    );
    for f in &features {
        let _ = writeln!(
            toml,
            "{} = {{ vertex = {}, side = \"{}\"{} }}  # {}",
            f.name,
            f.vertex,
            side_name(f.side),
            if f.seen_in.front {
                ""
            } else {
                ", seen_in = [\"profile\"]"
            },
            meaning(&f.name)
        );
    }
    for (spec, part) in specs.iter().zip(&parts) {
        let _ = writeln!(
            toml,
            "\n[[parts]]\nname = \"{}\"\nfeatures = [{}]",
            spec.name,
            spec.features
                .iter()
                .map(|f| format!("\"{f}\""))
                .collect::<Vec<_>>()
                .join(", ")
        );
        let _ = writeln!(
            toml,
            "# {} vertices; [a, b] is the range a..=b",
            part.vertices.len()
        );
        let _ = writeln!(toml, "vertices = [{}]", ranges(&part.vertices));
    }
    write(&head_dir.join("head.toml"), &toml)?;
    let modes = data
        .modes()
        .map_err(|e| e.to_string())?
        .truncated(SHIPPED_MODES);
    write_atomic(&head_dir.join("identity.modes"), &modes.to_bytes()).map_err(|e| e.to_string())?;
    let expressions = data.expressions().map_err(|e| e.to_string())?;
    write_atomic(
        &head_dir.join("expressions.modes"),
        &expressions.offsets().to_bytes(),
    )
    .map_err(|e| e.to_string())?;
    // The head prepared from the files just written, as a user's run reads them.
    let shipped = face_core::io::definition::read_model(&head_dir.join("head.toml"))
        .map_err(|e| e.to_string())?;
    write_atomic(
        &head_dir.join("head.prepared"),
        &face_core::io::prepared::prepared_bytes(&shipped.model),
    )
    .map_err(|e| e.to_string())?;

    let mut vocab = String::from(
        "# The feature vocabulary: the points a user marks on the photos.\n\
         # side: mid (on the midsagittal plane), r / l (the subject's own right / left).\n\
         # seen_in: the views in which the point is normally visible (a right profile\n\
         # shows mid and r points; a left profile mid and l points).\n\
         # ibug68: 0-based index in the iBUG/Multi-PIE 68-point markup (300-W .pts files\n\
         # are 1-based: add one), where the feature is exactly one of those points.\n\
         # Made by `cargo run -p xtask -- assets` from the project's features.json.\n",
    );
    for f in &data.features {
        let feature = &f.feature;
        let seen: Vec<&str> = [
            (feature.seen_in.front, "\"front\""),
            (feature.seen_in.profile, "\"profile\""),
        ]
        .iter()
        .filter(|(s, _)| *s)
        .map(|(_, n)| *n)
        .collect();
        let _ = writeln!(
            vocab,
            "\n[[feature]]\nname = \"{}\"\nmeaning = \"{}\"\nside = \"{}\"\nseen_in = [{}]",
            feature.name,
            meaning(&feature.name),
            side_name(feature.side),
            seen.join(", ")
        );
        if let Some(i) = f.ibug68 {
            let _ = writeln!(vocab, "ibug68 = {i}");
        }
    }
    write(&root.join("assets/vocabulary.toml"), &vocab)?;

    let example = root.join("assets/examples/person-1");
    std::fs::create_dir_all(&example).map_err(|e| e.to_string())?;
    let params = SceneParams {
        focal_px: (2400.0, 2400.0),
        baseline_cm: (100.0, 100.0),
        noise_px: (0.5, 0.5),
        ..Default::default()
    };
    let scene = random_scene(&data, &mut Rng::new(1), &params);
    let size = [2000, 3000];
    let camera = PairCamera {
        focal_px: 2400.0,
        baseline: 100.0,
        units: Units::Cm,
        side: params.side,
        principal_px: [[1000.0, 1500.0]; 2],
    };
    assert_eq!(camera.rig(), scene.views.rig, "the example's camera");
    let rounded = |m: &std::collections::BTreeMap<String, nalgebra::Point2<f64>>| {
        m.iter()
            .map(|(k, p)| (k.clone(), p.map(|c| (c * 1000.0).round() / 1000.0)))
            .collect()
    };
    let views = views_json(
        &CameraSpec::Pair(camera),
        camera.units,
        camera.side,
        Marks::points([&rounded(&scene.views.front), &rounded(&scene.views.profile)]),
        [Some(size); 2],
        [Some("front.jpg"), Some("profile.jpg")],
    );
    write(&example.join("views.json"), &views)?;
    for (name, cam) in [
        ("front.jpg", &scene.views.rig.front),
        ("profile.jpg", &scene.views.rig.profile),
    ] {
        let img = face_core::synthetic::photo::render(
            cam,
            &scene.truth_in_rig,
            &data.neutral.triangles,
            size,
        );
        let mut jpeg = Vec::new();
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, 85)
            .encode_image(&img)
            .map_err(|e| e.to_string())?;
        write_atomic(&example.join(name), &jpeg).map_err(|e| e.to_string())?;
    }
    phone_example(&data, &root.join("assets/examples/phone-1"))?;
    println!("assets written under {}", root.join("assets").display());
    Ok(())
}

/// The phone example: see the crate docs.
fn phone_example(data: &IctData, dir: &Path) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| e.to_string())?;
    // A side photo within 10 degrees of the side, as most people take it.
    let params = PhoneParams {
        side_deg: (80.0, 100.0),
        ..Default::default()
    };
    let scene = phone_scene(data, &mut Rng::new(1), &params);
    let vertex = |name: &str| {
        data.features
            .iter()
            .find(|f| f.feature.name == name)
            .map(|f| f.feature.vertex as usize)
            .ok_or_else(|| format!("no feature {name}"))
    };
    let eyes = (scene.truth_in_model[vertex("eye_r_outer")?]
        - scene.truth_in_model[vertex("eye_l_outer")?])
    .norm();
    let camera = CameraSpec::Estimate(EstimateSpec {
        focal_px: [None, None],
        locked: [false, false],
        known_length: Some(KnownLength {
            between: ["eye_r_outer".into(), "eye_l_outer".into()],
            length: (eyes * 10.0).round() / 10.0,
        }),
    });
    let rounded = |m: &std::collections::BTreeMap<String, nalgebra::Point2<f64>>| {
        m.iter()
            .map(|(k, p)| (k.clone(), p.map(|c| (c * 10.0).round() / 10.0)))
            .collect()
    };
    let views = views_json(
        &camera,
        Units::Cm,
        params.side,
        Marks::points([&rounded(&scene.views.front), &rounded(&scene.views.profile)]),
        [Some(scene.size_px); 2],
        [Some("front.jpg"), Some("profile.jpg")],
    );
    write_atomic(&dir.join("views.json"), views.as_bytes()).map_err(|e| e.to_string())?;
    for (name, cam, lens) in [
        ("front.jpg", &scene.views.rig.front, scene.lenses_mm[0]),
        ("profile.jpg", &scene.views.rig.profile, scene.lenses_mm[1]),
    ] {
        let img = face_core::synthetic::photo::render(
            cam,
            &scene.truth_in_rig,
            &data.neutral.triangles,
            scene.size_px,
        );
        let mut jpeg = Vec::new();
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, 80)
            .encode_image(&img)
            .map_err(|e| e.to_string())?;
        write_atomic(&dir.join(name), &with_lens_exif(&jpeg, lens)?).map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// `jpeg` with an EXIF segment holding `FocalLengthIn35mmFilm`.
fn with_lens_exif(jpeg: &[u8], lens_mm: f64) -> Result<Vec<u8>, String> {
    let field = exif::Field {
        tag: exif::Tag::FocalLengthIn35mmFilm,
        ifd_num: exif::In::PRIMARY,
        value: exif::Value::Short(vec![lens_mm.round() as u16]),
    };
    face_core::io::exif::with_exif(jpeg, &[field])
}
