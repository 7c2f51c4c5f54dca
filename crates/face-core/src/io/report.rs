//! The JSON report of one adaptation, format `face-report/1` (docs/formats.md):
//! what `face-cli adapt --report` and the app's export write.
use serde::Serialize;

use super::output::Frame;
use super::resolve::Estimated;
use crate::adapt::{Adaptation, PartOutcome, Placement, Stage};
use crate::calibrate::SizeSource;
use crate::camera::View;
use crate::model::Model;
use crate::prior::typical_max;

use super::views::Units;

#[derive(Serialize)]
/// The report (serialise it with `serde_json`).
pub struct Report {
    format: &'static str,
    units: &'static str,
    stage: &'static str,
    frame: &'static str,
    rigid: Rigid,
    #[serde(skip_serializing_if = "Option::is_none")]
    cameras: Option<Cameras>,
    #[serde(skip_serializing_if = "Option::is_none")]
    prior: Option<Prior>,
    points: Vec<Point>,
    symmetry_plane: Option<Plane>,
    parts: Vec<Part>,
    #[serde(skip_serializing_if = "Option::is_none")]
    texture: Option<TextureReport>,
    #[serde(skip_serializing_if = "Option::is_none")]
    expressions: Option<ExpressionsReport>,
    warnings: Vec<String>,
    timings_ms: Timings,
}

/// What the texture was made of.
#[derive(Serialize)]
struct TextureReport {
    size_px: u32,
    /// The photos it was made from, in order: front, then profile.
    photos: Vec<&'static str>,
    /// Shares of the head's texels: mostly from each photo, from a mirror
    /// image, filled from around.
    shares: crate::texture::Shares,
    /// The gain per channel (linear light) applied to each photo.
    gains: Vec<[f64; 3]>,
    ms: f64,
}

/// The expressions written with the head.
#[derive(Serialize)]
struct ExpressionsReport {
    /// Their names, as the GLB's morph targets have them.
    names: Vec<String>,
    /// How they were carried onto the person (`copy`, `local`, `gradient`).
    transfer: &'static str,
    ms: f64,
}

#[derive(Serialize)]
struct Rigid {
    omega_rad: f64,
    phi_rad: f64,
    kappa_rad: f64,
    translation: [f64; 3],
    scale: f64,
    rms: f64,
    evaluations: usize,
    termination: String,
}

#[derive(Serialize)]
struct Prior {
    modes: usize,
    /// The mode weights, in standard deviations of the population.
    weights: Vec<f64>,
    /// `sqrt(sum w_k^2)`: how far the face is from the average one.
    mahalanobis: f64,
    /// The norm below which 99.9 % of the population lies.
    mahalanobis_typical_max: f64,
    /// The standard deviation of a point assumed, in `units`.
    point_sd: f64,
    omega_rad: f64,
    phi_rad: f64,
    kappa_rad: f64,
    translation: [f64; 3],
    scale: f64,
    rounds: usize,
    evaluations: usize,
}

/// The cameras estimated from the marks (`estimate` views files).
#[derive(Serialize)]
struct Cameras {
    model: &'static str,
    front: EstimatedCamera,
    profile: EstimatedCamera,
    /// The head's rotation from one camera to the other.
    angle_deg: f64,
    angle_sd_deg: f64,
    /// The head's size over the model's mean head's.
    size: f64,
    /// Its standard deviation as a fraction (0 with a known length).
    size_sd: f64,
    /// `known-length` or `prior`.
    size_from: &'static str,
    starts: usize,
    iterations: usize,
}

#[derive(Serialize)]
struct EstimatedCamera {
    focal_px: f64,
    focal_sd_px: f64,
    guess_px: Option<f64>,
    guess_from: String,
    /// From the projection centre to the head's centre, `units`.
    distance: f64,
    distance_sd: f64,
    /// RMS reprojection error of the fitted head's nodes.
    rms_px: f64,
    marks: usize,
    /// Rows: the camera's right, down and forward axes in the frontal
    /// camera's frame (as `calibrated-pair`).
    rotation: [[f64; 3]; 3],
    centre: [f64; 3],
}

#[derive(Serialize)]
struct Point {
    name: String,
    rule: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    counterpart: Option<String>,
    position_rig: [f64; 3],
    /// Reprojection error of the triangulated point (both-view points).
    #[serde(skip_serializing_if = "Option::is_none")]
    triangulation_px: Option<[f64; 2]>,
    /// 3D distance of the model node from the point after each stage.
    rigid_distance: f64,
    /// After the prior stage, where it ran.
    #[serde(skip_serializing_if = "Option::is_none")]
    prior_distance: Option<f64>,
    /// The prior's robust weight (1 = fully trusted; low = probably misplaced).
    #[serde(skip_serializing_if = "Option::is_none")]
    robust_weight: Option<f64>,
    final_distance: f64,
    /// Reprojection error of the final node in each view that saw it.
    final_px: [Option<f64>; 2],
}

#[derive(Serialize)]
struct Plane {
    normal: [f64; 3],
    offset: f64,
}

#[derive(Serialize)]
struct Part {
    name: String,
    status: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    reason: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    rotation_deg: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    rotation_rule: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    scale: Option<[f64; 3]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    translation_model: Option<[f64; 3]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    rms_before: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    rms_after: Option<f64>,
    clamped: Vec<String>,
}

#[derive(Serialize)]
struct Timings {
    load: f64,
    points: f64,
    rigid: f64,
    prior: f64,
    parts: f64,
    mesh: f64,
    write: f64,
    total: f64,
}

fn arr(v: &nalgebra::Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

impl Report {
    /// The report of `a`, an adaptation of `m` at `stage`, written in
    /// `frame`; `seconds` = (load, write, total) of the run around it.
    pub fn new(
        m: &Model,
        units: Units,
        a: &Adaptation,
        stage: Stage,
        frame: Frame,
        seconds: [f64; 3],
    ) -> Report {
        let [load_s, write_s, total_s] = seconds;
        let pose = a.rigid.pose;
        let points = a
            .points
            .iter()
            .zip(&a.residuals)
            .map(|(p, r)| {
                let (rule, counterpart, triangulation_px) = match &p.placement {
                    Placement::BothViews { residual_px } => {
                        ("both-views", None, Some(*residual_px))
                    }
                    Placement::Mirrored { counterpart } => {
                        ("mirrored", Some(counterpart.clone()), None)
                    }
                    Placement::Midplane => ("midplane", None, None),
                    Placement::ModelDepth => ("model-depth", None, None),
                    Placement::PriorDepth => ("prior-depth", None, None),
                };
                Point {
                    name: m.features[p.feature].name.clone(),
                    rule,
                    counterpart,
                    position_rig: arr(&p.point_in_rig.coords),
                    triangulation_px,
                    rigid_distance: r.rigid,
                    prior_distance: r.prior,
                    robust_weight: r.robust_weight,
                    final_distance: r.full,
                    final_px: r.px,
                }
            })
            .collect();
        let parts = m
            .parts
            .iter()
            .zip(&a.parts)
            .map(|(part, o)| match o {
                PartOutcome::Fitted(f) => Part {
                    name: part.name.clone(),
                    status: "fitted",
                    reason: None,
                    rotation_deg: Some(f.rotation_angle.to_degrees()),
                    rotation_rule: Some(format!("{:?}", f.rotation_used)),
                    scale: Some(arr(&f.scale)),
                    translation_model: Some(arr(&f.translation)),
                    rms_before: Some(f.rms_before),
                    rms_after: Some(f.rms_after),
                    clamped: f.clamped.clone(),
                },
                PartOutcome::Rigid { .. } => Part {
                    name: part.name.clone(),
                    status: "rigid",
                    reason: o.reason(),
                    rotation_deg: None,
                    rotation_rule: None,
                    scale: None,
                    translation_model: None,
                    rms_before: None,
                    rms_after: None,
                    clamped: vec![],
                },
            })
            .collect();
        let t = a.timings;
        Report {
            format: "face-report/1",
            units: units.name(),
            stage: match stage {
                Stage::Rigid => "rigid",
                Stage::Prior => "prior",
                Stage::Full => "full",
            },
            frame: if frame == Frame::Model {
                "model"
            } else {
                "world"
            },
            rigid: Rigid {
                omega_rad: pose.omega,
                phi_rad: pose.phi,
                kappa_rad: pose.kappa,
                translation: arr(&pose.translation),
                scale: pose.scale,
                rms: a.rigid.rms,
                evaluations: a.rigid.evaluations,
                termination: format!("{:?}", a.rigid.termination),
            },
            cameras: None,
            prior: a.prior.as_ref().map(|p| Prior {
                modes: p.weights.len(),
                weights: p.weights.clone(),
                mahalanobis: p.mahalanobis,
                mahalanobis_typical_max: typical_max(p.weights.len()),
                point_sd: p.point_sd,
                omega_rad: p.pose.omega,
                phi_rad: p.pose.phi,
                kappa_rad: p.pose.kappa,
                translation: arr(&p.pose.translation),
                scale: p.pose.scale,
                rounds: p.rounds,
                evaluations: p.evaluations,
            }),
            points,
            symmetry_plane: a.symmetry_plane.map(|p| Plane {
                normal: arr(&p.normal),
                offset: p.offset,
            }),
            parts,
            texture: None,
            expressions: None,
            warnings: a.warnings.iter().map(ToString::to_string).collect(),
            timings_ms: Timings {
                load: load_s * 1e3,
                points: t.points_s * 1e3,
                rigid: t.rigid_s * 1e3,
                prior: t.prior_s * 1e3,
                parts: t.parts_s * 1e3,
                mesh: t.mesh_s * 1e3,
                write: write_s * 1e3,
                total: total_s * 1e3,
            },
        }
    }
}

impl Report {
    /// The report with `warnings` about its input (marks ignored) first.
    pub fn with_input_warnings(mut self, warnings: &[String]) -> Report {
        self.warnings.splice(0..0, warnings.iter().cloned());
        self
    }

    /// The report with the texture made for it from `photos` (their names)
    /// in `seconds`.
    pub fn with_texture(
        mut self,
        texture: &crate::texture::Texture,
        photos: Vec<&'static str>,
        seconds: f64,
    ) -> Report {
        self.texture = Some(TextureReport {
            size_px: texture.image.width(),
            photos,
            shares: texture.shares.clone(),
            gains: texture.gains.clone(),
            ms: seconds * 1e3,
        });
        self
    }

    /// The report with the expressions written with the head, carried
    /// `how` in `seconds`.
    pub fn with_expressions(
        mut self,
        carried: &crate::expressions::Carried,
        how: crate::expressions::Transfer,
        seconds: f64,
    ) -> Report {
        self.expressions = Some(ExpressionsReport {
            names: carried.names.clone(),
            transfer: how.name(),
            ms: seconds * 1e3,
        });
        self
    }

    /// The report with the cameras that were estimated for it, and the
    /// estimate's warnings first among its warnings.
    pub fn with_cameras(mut self, estimated: &Estimated) -> Report {
        let e = &estimated.estimate;
        let camera = |v: usize| {
            let view = if v == 0 { View::Front } else { View::Profile };
            let cam = e.rig.camera(view);
            let r = cam
                .camera_from_rig
                .rotation
                .to_rotation_matrix()
                .into_inner();
            let c = cam.centre_in_rig();
            let (guess, from) = &estimated.guesses[v];
            EstimatedCamera {
                focal_px: e.cameras[v].focal_px,
                focal_sd_px: e.cameras[v].focal_sd_px,
                guess_px: *guess,
                guess_from: from.to_string(),
                distance: e.cameras[v].distance,
                distance_sd: e.cameras[v].distance_sd,
                rms_px: e.cameras[v].rms_px,
                marks: e.cameras[v].marks,
                rotation: std::array::from_fn(|i| std::array::from_fn(|j| r[(i, j)])),
                centre: [c.x, c.y, c.z],
            }
        };
        self.cameras = Some(Cameras {
            model: "estimate",
            front: camera(0),
            profile: camera(1),
            angle_deg: e.angle_deg,
            angle_sd_deg: e.angle_sd_deg,
            size: e.size,
            size_sd: e.size_sd,
            size_from: match e.size_from {
                SizeSource::KnownLength => "known-length",
                SizeSource::Prior => "prior",
            },
            starts: e.starts,
            iterations: e.iterations,
        });
        let mut warnings: Vec<String> = e.warnings.iter().map(ToString::to_string).collect();
        warnings.append(&mut self.warnings);
        self.warnings = warnings;
        self
    }
}
