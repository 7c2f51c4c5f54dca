//! What is derived from the document: the cameras, the adaptation, the
//! residuals and the 3D view's frame (posed by the expression weights of
//! [`super::UiState::expressions`], from the expressions carried onto the
//! adaptation once).
use std::collections::BTreeMap;
use std::sync::Arc;
use std::time::Instant;

use face_core::adapt::{
    AdaptOptions, Adaptation, SUSPECT_WEIGHT, VertexMark, Warning, adapt_with, landmarks_beside,
    users_own,
};
use face_core::calibrate::{
    CameraGuess, EstimateInput, EstimateOptions, RigEstimate, estimate_rig, reestimate,
};
use face_core::camera::{ProfileSide, Rig};
use face_core::expressions::{Carried, Transfer};
use face_core::io::output::expressions_of;
use face_core::io::views::Units;
use nalgebra::{Point2, Point3};

use super::FaceApp;
use crate::document::{EstimateSetup, Mark, VIEWS, slot};
use crate::project::Shown;
use crate::viewport::{self};

/// Derived from the document by the last adaptation.
#[derive(Default)]
pub struct Derived {
    /// What it was made from.
    made_from: Option<MadeFrom>,
    /// The adaptation, or why there is none.
    pub result: Option<Result<Adaptation, String>>,
    /// Per view: feature -> reprojection error in pixels of the shown mesh.
    pub residual_px: [BTreeMap<String, f64>; 2],
    /// Per view: feature -> the mark's own deviation, pixels, where it has
    /// one ([`crate::document::Document::point_sd`]).
    pub mark_sd_px: [BTreeMap<String, f64>; 2],
    /// Per view: feature -> the shown mesh's node in the photo.
    pub node_px: [BTreeMap<String, Point2<f64>>; 2],
    /// The 3D view's mesh, posed by the expression weights `frame_weights`.
    pub frame: Option<Shown3d>,
    /// The expression weights `frame` shows.
    frame_weights: Vec<f32>,
    /// How many adaptations were made: names the one in `result`.
    pub(super) adaptations: u64,
    /// The model's expressions carried onto one adaptation; made for the
    /// first frame that shows a weight, kept until the adaptation changes.
    carried: Option<CarriedFor>,
    /// Time of the last adaptation, milliseconds.
    pub adapt_ms: f64,
    /// Features the prior's robust loss distrusts (probably misplaced).
    pub suspect: std::collections::BTreeSet<String>,
    /// Per view, the found points the head leaves behind to follow the
    /// user's correction of the feature in the other photo.
    pub left_behind: [std::collections::BTreeSet<String>; 2],
    /// The cameras the adaptation ran on.
    pub rig: Option<Rig>,
    /// The camera estimate (in [`crate::document::CameraMode::Estimate`]), or why there is none.
    pub estimate: Option<Result<RigEstimate, String>>,
    /// What the last estimate was made from, besides the marks: a warm
    /// start needs the same.
    estimate_key: Option<EstimateKey>,
    /// Time of the last camera estimate, milliseconds.
    pub estimate_ms: f64,
    /// The 3D view's texture ("Texture" toggle), made from this adaptation.
    pub(super) skin: super::skin::ViewSkin,
}

impl Derived {
    /// The model's expressions carried onto the current adaptation, where
    /// [`FaceApp::carry_expressions`] has carried them since it was made.
    pub(super) fn carried(&self) -> Option<&Carried> {
        self.carried
            .as_ref()
            .filter(|c| c.adaptation == self.adaptations)?
            .carried
            .as_ref()
    }
}

/// The model's expressions carried onto adaptation number `adaptation`
/// (`Derived::adaptations`): offsets in its model frame, rig units
/// (`None`: the model has none).
struct CarriedFor {
    adaptation: u64,
    carried: Option<Carried>,
}

/// The document version and the stage shown that [`Derived`] was made from.
#[derive(Clone, Copy, Debug, PartialEq)]
struct MadeFrom {
    version: u64,
    stage: Shown,
    /// Made during a drag: without the landmarks.
    dragging: bool,
}

/// What a camera estimate depends on besides the marks.
#[derive(Clone, Debug, PartialEq)]
struct EstimateKey {
    setup: EstimateSetup,
    sizes: [[u32; 2]; 2],
    units: Units,
    side: ProfileSide,
}

/// The 3D view's mesh with its centre and radius (model frame).
pub struct Shown3d {
    /// The mesh.
    pub frame: Arc<viewport::Frame>,
    /// The centre of its box.
    pub centre: glam::Vec3,
    /// Half its box's diagonal.
    pub radius: f32,
}

impl FaceApp {
    /// Re-adapts when the document or the shown stage changed; then the
    /// 3D view's texture follows, once the head has settled.
    pub fn refresh(&mut self) {
        self.readapt();
        self.update_skin();
    }

    fn readapt(&mut self) {
        let key = MadeFrom {
            version: self.history.version,
            stage: self.settings.stage,
            dragging: self.history.dragging(),
        };
        if self.derived.made_from == Some(key) {
            // New weights: the same mesh posed otherwise.
            if self.derived.frame_weights != self.ui.expressions {
                self.pose_frame();
            }
            return;
        }
        let before = self.derived.made_from;
        // Showing another stage of the same adaptation needs no new one.
        if before.map(|b| (b.version, b.stage.adapted(), b.dragging))
            != Some((key.version, key.stage.adapted(), key.dragging))
        {
            let t = Instant::now();
            let [front, profile] = VIEWS.map(|v| self.settled(v));
            let rig = match self.history.doc.given_rig() {
                Some(rig) => {
                    self.derived.estimate = None;
                    Ok(rig)
                }
                None => self.estimate_cameras([&front, &profile]),
            };
            self.derived.rig = rig.as_ref().ok().copied();
            // One photo: the depth is the estimate's head's (a guess).
            let one_photo_head = match &self.derived.estimate {
                Some(Ok(e)) => e.one_photo_head(),
                _ => None,
            };
            let options = AdaptOptions {
                stage: key.stage.adapted(),
                one_photo_head,
                ..Default::default()
            };
            let landmarks = self.landmarks([&front, &profile]);
            let result = rig.and_then(|rig| {
                let views = face_core::adapt::Views {
                    rig,
                    front,
                    profile,
                    landmarks,
                    point_sd: VIEWS.map(|v| self.history.doc.point_sd(v)),
                };
                adapt_with(&self.model.model, &views, &options).map_err(|e| e.to_string())
            });
            self.derived.suspect = match &result {
                Ok(a) => a
                    .residuals
                    .iter()
                    .filter(|r| r.robust_weight.is_some_and(|w| w < SUSPECT_WEIGHT))
                    .map(|r| self.model.model.features[r.feature].name.clone())
                    .collect(),
                Err(_) => Default::default(),
            };
            self.derived.left_behind = Default::default();
            for w in result.iter().flat_map(|a| &a.warnings) {
                if let Warning::FoundLeftBehind { feature, view, .. } = w {
                    self.derived.left_behind[slot(*view)].insert(feature.clone());
                }
            }
            self.derived.result = Some(result);
            self.derived.adaptations += 1;
            self.derived.adapt_ms = t.elapsed().as_secs_f64() * 1e3;
        }
        self.derived.made_from = Some(key);
        self.derive();
    }

    /// A view's placed marks, none while it waits for its anchors: a half-
    /// anchored photo does not take the head of the other away.
    fn settled(&self, view: face_core::camera::View) -> BTreeMap<String, Point2<f64>> {
        match self.next_anchor(view) {
            Some(_) => BTreeMap::new(),
            None => self.history.doc.placed(view),
        }
    }

    /// Each view's landmarks; none while the view has no settled marks
    /// (`marks`), nor during a drag: a fit with hundreds of them takes a
    /// hundred milliseconds where the marks alone take a few, so the head
    /// follows the pointer on the marks and takes the landmarks in when
    /// the point is let go. The frontal ones near a point of the user's own
    /// give way to it ([`landmarks_beside`]), as `face-cli` does with the
    /// saved file.
    fn landmarks(&self, marks: [&BTreeMap<String, Point2<f64>>; 2]) -> [Vec<VertexMark>; 2] {
        let doc = &self.history.doc;
        let [front, profile] = marks;
        let mut out: [Vec<VertexMark>; 2] = Default::default();
        if self.history.dragging() {
            return out;
        }
        if !front.is_empty() && !doc.landmarks[0].is_empty() {
            let found = doc.point_sd(face_core::camera::View::Front);
            let own = users_own(front.keys(), &found);
            out[0] = landmarks_beside(&self.model.model, &doc.landmarks[0], own);
        }
        if !profile.is_empty() {
            out[1] = doc.landmarks[1].clone();
        }
        out
    }

    /// Both cameras estimated from the marks ([`CameraMode::Estimate`]),
    /// warm-started from the last estimate where only the marks changed.
    pub(super) fn estimate_cameras(
        &mut self,
        marks: [&BTreeMap<String, Point2<f64>>; 2],
    ) -> Result<Rig, String> {
        let doc = &self.history.doc;
        let setup = &doc.estimate;
        // Not an error yet: a new document has no marks.
        if marks.iter().all(|m| m.len() < 6) {
            self.derived.estimate = None;
            self.derived.estimate_key = None;
            return Err(
                "open two photos and place at least six points in each: the cameras are then estimated from them"
                    .into(),
            );
        }
        let t = Instant::now();
        let sizes = VIEWS.map(|v| doc.size(v));
        let landmarks = self.landmarks(marks);
        let key = EstimateKey {
            setup: doc.estimate.clone(),
            sizes,
            units: doc.camera.units,
            side: doc.camera.side,
        };
        let point_sd = VIEWS.map(|v| doc.point_sd(v));
        let input = EstimateInput {
            mark_sd_px: [&point_sd[0], &point_sd[1]],
            marks,
            landmarks: [&landmarks[0], &landmarks[1]],
            cameras: std::array::from_fn(|k| CameraGuess {
                size_px: sizes[k],
                focal_px: setup.focal_px[k],
                locked: setup.locked[k],
            }),
            side: doc.camera.side,
            known_length: setup.length(),
            rig_per_model: self.model.units.metres() / doc.camera.units.metres(),
        };
        let options = EstimateOptions::default();
        let warm = match (&self.derived.estimate, &self.derived.estimate_key) {
            (Some(Ok(e)), Some(k)) if *k == key => {
                reestimate(&self.model.model, &input, &options, &e.state).ok()
            }
            _ => None,
        };
        let result = match warm {
            Some(e) => Ok(e),
            None => estimate_rig(&self.model.model, &input, &options),
        }
        .map_err(|e| format!("camera estimate: {e}"));
        let rig = result.as_ref().map(|e| e.rig).map_err(Clone::clone);
        self.derived.estimate = Some(result);
        self.derived.estimate_key = Some(key);
        self.derived.estimate_ms = t.elapsed().as_secs_f64() * 1e3;
        rig
    }

    /// The shown mesh of the adaptation (rig frame).
    pub fn shown_vertices(&self) -> Option<&[nalgebra::Point3<f64>]> {
        let a = self.adaptation()?;
        Some(match self.settings.stage {
            Shown::Rigid => &a.rigid_vertices,
            Shown::Prior | Shown::Full => &a.vertices,
        })
    }

    pub(super) fn derive(&mut self) {
        let doc = &self.history.doc;
        let rig = self.derived.rig.unwrap_or_else(|| doc.camera.rig());
        let mut residual_px: [BTreeMap<String, f64>; 2] = Default::default();
        let mut node_px: [BTreeMap<String, Point2<f64>>; 2] = Default::default();
        if let Some(vertices) = self.shown_vertices() {
            for view in VIEWS {
                let k = slot(view);
                let camera = rig.camera(view);
                for (name, mark) in &doc.marks[k] {
                    let (Mark::At(p), Some(f)) = (mark, self.model.model.feature_index(name))
                    else {
                        continue;
                    };
                    let v = vertices[self.model.model.features[f].vertex as usize];
                    if let Some(q) = camera.project(&v) {
                        residual_px[k].insert(name.clone(), (q - p).norm());
                        node_px[k].insert(name.clone(), q);
                    }
                }
            }
        }
        self.derived.residual_px = residual_px;
        self.derived.mark_sd_px = VIEWS.map(|v| doc.point_sd(v));
        self.derived.node_px = node_px;
        self.pose_frame();
    }

    /// The 3D view's frame: the shown mesh with the expression weights of
    /// the UI state (the residuals and the wireframes keep the neutral
    /// mesh: the photos show the face the marks were put on).
    fn pose_frame(&mut self) {
        let weights = self.ui.expressions.clone();
        let posed = weights.iter().any(|&w| w != 0.0);
        if posed {
            self.carry_expressions();
        }
        let carried = self.derived.carried().filter(|_| posed);
        let frame = match (self.adaptation(), self.shown_vertices()) {
            (Some(a), Some(vertices)) => Some(frame_3d(
                a,
                vertices,
                carried.map(|c| (c, weights.as_slice())),
                &self.model.model.mesh.triangles,
            )),
            _ => None,
        };
        self.derived.frame = frame;
        self.derived.frame_weights = weights;
    }

    /// Carries the model's expressions onto the adaptation, unless they
    /// were for this one. Done once per adaptation, and only once a weight
    /// is set: the copy of 53 expressions takes milliseconds, which a
    /// drag of a point with the neutral face shown need not spend. (A
    /// [`Transfer::Copy`] depends on the units alone, but keying on the
    /// adaptation holds for the other transfers too.)
    pub(super) fn carry_expressions(&mut self) {
        let n = self.derived.adaptations;
        if self
            .derived
            .carried
            .as_ref()
            .is_some_and(|c| c.adaptation == n)
        {
            return;
        }
        let Some(Ok(a)) = &self.derived.result else {
            self.derived.carried = None;
            return;
        };
        // The export writes these too (`files::export_mesh`).
        let units = self.history.doc.camera.units;
        let carried = expressions_of(&self.model, a, units, Transfer::Copy);
        self.derived.carried = Some(CarriedFor {
            adaptation: n,
            carried,
        });
    }
}

/// The 3D view's vertices: the shown mesh in the model frame, posed by
/// `expressions` (the carried offsets, model frame, and their weights), with
/// normals. The centre and radius are the neutral mesh's, so that the view
/// stays put while a weight moves.
fn frame_3d(
    a: &Adaptation,
    vertices: &[Point3<f64>],
    expressions: Option<(&Carried, &[f32])>,
    triangles: &[[u32; 3]],
) -> Shown3d {
    let neutral: Vec<Point3<f64>> = vertices.iter().map(|v| a.to_model_frame(v)).collect();
    let (mut lo, mut hi) = (glam::Vec3::splat(f32::MAX), glam::Vec3::splat(f32::MIN));
    for p in &neutral {
        let q = glam::Vec3::new(p.x as f32, p.y as f32, p.z as f32);
        lo = lo.min(q);
        hi = hi.max(q);
    }
    let positions = match expressions {
        Some((carried, weights)) => carried.apply(&neutral, weights),
        None => neutral,
    };
    let normals = face_core::io::export::vertex_normals(&positions, triangles);
    let out = positions
        .iter()
        .zip(&normals)
        .map(|(p, n)| viewport::Vertex {
            position: [p.x as f32, p.y as f32, p.z as f32],
            normal: [n.x as f32, n.y as f32, n.z as f32],
        })
        .collect();
    let frame = viewport::Frame { vertices: out };
    Shown3d {
        frame: Arc::new(frame),
        centre: (lo + hi) / 2.0,
        radius: ((hi - lo).length() / 2.0).max(1e-6),
    }
}
