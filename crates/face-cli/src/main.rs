//! `face-cli`: adapt the generic head to a person's two photos.
//!
//! Exit codes: 0 success, 2 bad input or usage, 1 internal failure.
mod batch;
mod detect;
mod expressions;
mod job;
mod texture;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};

#[derive(Parser)]
#[command(
    name = "face-cli",
    version,
    about = "Adapt a generic 3D head to a frontal and a profile photo (Sarris & Strintzis)."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Adapt the head to one views file, or to every views file of a batch manifest.
    #[command(after_help = "Examples:
  face-cli adapt --views assets/examples/person-1/views.json --out head.glb --report report.json
  face-cli adapt --views phone.json --out head.glb --resolved-views cameras.json
  face-cli adapt --views views.json --model my_head.toml --out head.obj --frame world
  face-cli adapt --batch people.jsonl --out-dir heads/
  face-cli adapt --front front.jpg --profile side.jpg --out head.glb

The views file is format face-views/1 (docs/formats.md). Without --model the shipped
ICT-FaceKit head is used. glTF output is in metres; OBJ output in the views file's units.")]
    Adapt(AdaptArgs),
    /// Find the feature points in a frontal and a profile photo and write them as a views file.
    #[command(after_help = "Examples:
  face-cli detect --front front.jpg --profile side.jpg --out views.json --report found.json
  face-cli adapt --views views.json --out head.glb

The views file's camera is `estimate`: adapt takes each lens from the photo's EXIF.
Check the points in the app (face-app views.json) before adapting where the report
gives a point low confidence.")]
    Detect(detect::DetectArgs),
}

/// The side of the face a profile photo shows.
#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum SideArg {
    /// The subject's right side (the face looks to the image's right).
    Right,
    /// The subject's left side (the face looks to the image's left).
    Left,
}

impl From<SideArg> for face_core::camera::ProfileSide {
    fn from(s: SideArg) -> Self {
        match s {
            SideArg::Right => Self::Right,
            SideArg::Left => Self::Left,
        }
    }
}

#[derive(clap::Args)]
pub(crate) struct AdaptArgs {
    /// The views file (face-views/1 JSON).
    #[arg(long, required_unless_present_any = ["batch", "front"], conflicts_with_all = ["batch", "front"])]
    views: Option<PathBuf>,
    /// A frontal photo whose points are found automatically (instead of --views; with --profile).
    #[arg(long, requires = "profile", conflicts_with = "batch")]
    front: Option<PathBuf>,
    /// The profile photo for --front.
    #[arg(long, requires = "front")]
    profile: Option<PathBuf>,
    /// The side the profile shows, with --front (found from the photo when not given).
    #[arg(long, value_enum, requires = "front")]
    side: Option<SideArg>,
    /// A manifest: one views file per line (a JSON string, or {"views": ..., "name": ...}); `-`
    /// reads it from standard input.
    #[arg(long, requires = "out_dir")]
    batch: Option<PathBuf>,
    /// The model definition (face-model/1 TOML); default: the shipped head.
    #[arg(long)]
    model: Option<PathBuf>,
    /// Output mesh: .glb (default) or .obj (with .mtl beside it).
    #[arg(long, default_value = "head.glb", conflicts_with = "batch")]
    out: PathBuf,
    /// Output directory for --batch.
    #[arg(long)]
    out_dir: Option<PathBuf>,
    /// Output format for --batch (a single run takes it from --out's extension).
    #[arg(long, value_enum, default_value_t = FormatArg::Glb, requires = "batch")]
    format: FormatArg,
    /// Write a JSON report (pose, residuals, parts, warnings, timings).
    #[arg(long, conflicts_with = "batch")]
    report: Option<PathBuf>,
    /// How far to adapt.
    #[arg(long, value_enum, default_value_t = StageArg::Full)]
    stage: StageArg,
    /// Write the cameras the adaptation used (estimated, for an `estimate` views file) as a
    /// calibrated-pair views file with the same marks.
    #[arg(long, conflicts_with = "batch")]
    resolved_views: Option<PathBuf>,
    /// Make no texture. By default one is made from the photos the views file names (or
    /// --front and --profile), into the GLB, or beside an OBJ as head.png.
    #[arg(long)]
    no_texture: bool,
    /// The texture's side in texels (the shipped head's two UV tiles share it side by side).
    #[arg(long, default_value_t = 2048, value_parser = clap::value_parser!(u32).range(16..=4096))]
    texture_size: u32,
    /// The texture's image format.
    #[arg(long, value_enum, default_value_t = TextureFormatArg::Png)]
    texture_format: TextureFormatArg,
    /// Also write a PNG of where each texel came from: red the front photo, green the profile
    /// (darker: from the mirror image), blue filled from around, black unused.
    #[arg(long, conflicts_with = "batch")]
    texture_sources: Option<PathBuf>,
    /// The expressions written into a GLB as morph targets (weights zero): `arkit`, the
    /// model's own (the shipped head's 53, in ARKit's naming: jawOpen, eyeBlink_L,
    /// mouthSmile_R, ...; the default where the model has them), or `none`. OBJ cannot carry
    /// them.
    #[arg(long, value_enum)]
    expressions: Option<ExpressionsArg>,
    /// How the expressions are carried onto the person: the model's offsets as they are
    /// (measured best on truth-known people), through the adaptation's local stretch, or by
    /// deformation transfer. Default: copy.
    #[arg(long, value_enum)]
    expression_transfer: Option<TransferArg>,
    /// Output frame: the model's own (upright, facing +z, at the measured size) or the rig's
    /// (eq. 1's, the calibrated pair's, or for `estimate` the frontal camera's).
    #[arg(long, value_enum, default_value_t = FrameArg::Model)]
    frame: FrameArg,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum StageArg {
    /// Triangulation and the rigid fit only.
    Rigid,
    /// Rigid, then the identity prior: the model's shape modes fitted to the points.
    Prior,
    /// Rigid, the prior, then the face parts and the border on what it leaves.
    Full,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum FormatArg {
    /// Binary glTF, in metres.
    Glb,
    /// Wavefront OBJ with its MTL, in the views' units.
    Obj,
}

impl FormatArg {
    pub(crate) fn extension(self) -> &'static str {
        match self {
            FormatArg::Glb => "glb",
            FormatArg::Obj => "obj",
        }
    }
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum TextureFormatArg {
    /// Lossless PNG.
    Png,
    /// JPEG (quality 92): about a fifth of the size.
    Jpeg,
}

impl From<TextureFormatArg> for face_core::texture::ImageFormat {
    fn from(f: TextureFormatArg) -> Self {
        match f {
            TextureFormatArg::Png => Self::Png,
            TextureFormatArg::Jpeg => Self::Jpeg,
        }
    }
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum ExpressionsArg {
    /// No morph targets.
    None,
    /// The model's expressions (the shipped head's: ICT-FaceKit's 53, in ARKit's naming).
    Arkit,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum TransferArg {
    /// The model's offsets as they are, in the person's units.
    Copy,
    /// Each offset through the adaptation's local linear map.
    Local,
    /// Deformation transfer (per-triangle gradients).
    Gradient,
}

impl From<TransferArg> for face_core::expressions::Transfer {
    fn from(t: TransferArg) -> Self {
        match t {
            TransferArg::Copy => Self::Copy,
            TransferArg::Local => Self::Local,
            TransferArg::Gradient => Self::Gradient,
        }
    }
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum FrameArg {
    /// The generic model's orientation and origin, at the measured size.
    Model,
    /// The rig frame, where the 3D points live: eq. (1)'s, the calibrated pair's, or for an
    /// `estimate` views file the frontal camera's (x along the image columns, y along the rows,
    /// z forward).
    World,
}

impl From<StageArg> for face_core::adapt::Stage {
    fn from(s: StageArg) -> Self {
        match s {
            StageArg::Rigid => Self::Rigid,
            StageArg::Prior => Self::Prior,
            StageArg::Full => Self::Full,
        }
    }
}

impl From<FrameArg> for face_core::io::output::Frame {
    fn from(f: FrameArg) -> Self {
        match f {
            FrameArg::Model => Self::Model,
            FrameArg::World => Self::World,
        }
    }
}

/// A failure: bad input (exit 2) or an internal error (exit 1).
pub(crate) enum Failure {
    Input(anyhow::Error),
    Internal(anyhow::Error),
}

impl Failure {
    fn code(&self) -> u8 {
        match self {
            Failure::Input(_) => 2,
            Failure::Internal(_) => 1,
        }
    }
    /// The message, safe to print (control characters escaped, capped).
    pub(crate) fn message(&self) -> String {
        match self {
            Failure::Input(e) | Failure::Internal(e) => shown(&format!("{e:#}")),
        }
    }
}

/// Text from files made safe to print: control characters escaped, at most
/// 2,000 characters.
pub(crate) fn shown(text: &str) -> String {
    face_core::io::printable(text, 2000)
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Detect(args) => detect::run(&args),
        Command::Adapt(args) => match &args.batch {
            Some(manifest) => batch::run(&args, manifest),
            None => job::run_single(&args),
        },
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("error: {}", f.message());
            ExitCode::from(f.code())
        }
    }
}
