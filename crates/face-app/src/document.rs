//! The persisted state of a session: the photos, the camera and the marks.
//! Everything the user can undo lives here, and nothing else does.
use std::collections::BTreeMap;
use std::path::PathBuf;

use face_core::adapt::{VertexMark, Views};
use face_core::calibrate::KnownLength;
use face_core::camera::{ProfileSide, Rig, View};
use face_core::io::views::{CameraSpec, EstimateSpec, PairCamera, Units};
use nalgebra::Point2;

/// What the user said of one feature in one photo. A feature with no mark
/// is not placed yet.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Mark {
    /// Placed at this pixel.
    At(Point2<f64>),
    /// Not visible in this photo (occluded, out of frame).
    Hidden,
}

/// The document.
#[derive(Clone, Debug, PartialEq)]
pub struct Document {
    /// The front and profile photos.
    pub photos: [Option<PathBuf>; 2],
    /// Their sizes in pixels (from the photo, or from the views file).
    pub sizes: [Option<[u32; 2]>; 2],
    /// How the cameras are known.
    pub mode: CameraMode,
    /// What is known of the cameras to estimate (used in
    /// [`CameraMode::Estimate`], kept in the others).
    pub estimate: EstimateSetup,
    /// The rig of eq. (1) (used in [`CameraMode::Pair`]); its units and
    /// profile side are the document's in every mode.
    pub camera: PairCamera,
    /// Per view, feature name -> mark.
    pub marks: [BTreeMap<String, Mark>; 2],
    /// Per view, the landmarks tied to the head's vertices from the photo's
    /// last detection (the frontal photo's MediaPipe landmarks, the
    /// profile's ear): the estimate and the prior fit them beside the marks.
    pub landmarks: [Vec<VertexMark>; 2],
    /// Feature -> where a detection (or the file read) put the point and
    /// its standard deviation there, pixels. It holds while the point stays
    /// there ([`Document::point_sd`]): a point the user moves has none.
    pub found_sd: [BTreeMap<String, (Point2<f64>, f64)>; 2],
}

/// The index of a view in the per-view arrays.
pub fn slot(view: View) -> usize {
    match view {
        View::Front => 0,
        View::Profile => 1,
    }
}

/// Both views, in slot order.
pub const VIEWS: [View; 2] = [View::Front, View::Profile];

impl Default for Document {
    fn default() -> Self {
        Document {
            photos: [None, None],
            sizes: [None, None],
            mode: CameraMode::default(),
            estimate: EstimateSetup::default(),
            camera: default_camera([None, None]),
            marks: [BTreeMap::new(), BTreeMap::new()],
            landmarks: Default::default(),
            found_sd: [BTreeMap::new(), BTreeMap::new()],
        }
    }
}

/// How the document's cameras are known.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum CameraMode {
    /// Estimated from the marks: any two photos (the default), with
    /// [`Document::estimate`].
    #[default]
    Estimate,
    /// The paper's orthogonal pair, [`Document::camera`].
    Pair,
    /// Two calibrated pinhole cameras, as a views file gave them.
    Calibrated(Rig),
}

/// What the user knows of the cameras to estimate.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EstimateSetup {
    /// Per view, a focal length guess in pixels (EXIF or typed).
    pub focal_px: [Option<f64>; 2],
    /// Per view, hold the focal length at the guess.
    pub locked: [bool; 2],
    /// A distance on the face the user knows (kept while not used, so that
    /// using it again brings it back).
    pub known_length: Option<KnownLength>,
    /// Whether the known length is used.
    pub use_known_length: bool,
}

impl EstimateSetup {
    /// As a views file's `estimate` camera.
    pub fn spec(&self) -> EstimateSpec {
        EstimateSpec {
            focal_px: self.focal_px,
            locked: std::array::from_fn(|k| self.locked[k] && self.focal_px[k].is_some()),
            known_length: self.known_length.clone().filter(|_| self.use_known_length),
        }
    }

    /// The known length where it is used and valid (two different
    /// features, a positive length).
    pub fn length(&self) -> Option<KnownLength> {
        self.known_length
            .clone()
            .filter(|k| self.use_known_length && k.between[0] != k.between[1] && k.length > 0.0)
    }
}

/// A sensible rig for photos of these sizes: principal points at the image
/// centres, a focal length of 1.2 times the longer side (a normal portrait
/// lens), a subject one metre from each camera.
pub fn default_camera(sizes: [Option<[u32; 2]>; 2]) -> PairCamera {
    let centre =
        |s: Option<[u32; 2]>| s.map_or([1000.0, 1500.0], |[w, h]| [w as f64 / 2.0, h as f64 / 2.0]);
    let longer = sizes
        .iter()
        .flatten()
        .map(|[w, h]| (*w).max(*h) as f64)
        .fold(0.0, f64::max);
    PairCamera {
        focal_px: if longer > 0.0 { 1.2 * longer } else { 2400.0 },
        baseline: 100.0,
        units: Units::Cm,
        side: ProfileSide::Right,
        principal_px: [centre(sizes[0]), centre(sizes[1])],
    }
}

impl Document {
    /// The placed marks of one view.
    pub fn placed(&self, view: View) -> BTreeMap<String, Point2<f64>> {
        self.marks[slot(view)]
            .iter()
            .filter_map(|(name, m)| match m {
                Mark::At(p) => Some((name.clone(), *p)),
                Mark::Hidden => None,
            })
            .collect()
    }

    /// The standard deviations of `view`'s points that are still where they
    /// were found.
    pub fn point_sd(&self, view: View) -> BTreeMap<String, f64> {
        let k = slot(view);
        (self.found_sd[k].iter())
            .filter(|(name, (at, _))| self.marks[k].get(*name) == Some(&Mark::At(*at)))
            .map(|(name, (_, sd))| (name.clone(), *sd))
            .collect()
    }

    /// What the core adapts to, on the cameras `rig`.
    pub fn views(&self, rig: Rig) -> Views {
        Views {
            rig,
            front: self.placed(View::Front),
            profile: self.placed(View::Profile),
            landmarks: self.landmarks.clone(),
            point_sd: [self.point_sd(View::Front), self.point_sd(View::Profile)],
        }
    }

    /// The cameras where the document gives them (not for an estimate).
    pub fn given_rig(&self) -> Option<Rig> {
        match &self.mode {
            CameraMode::Estimate => None,
            CameraMode::Pair => Some(self.camera.rig()),
            CameraMode::Calibrated(rig) => Some(*rig),
        }
    }

    /// The cameras as a views file describes them.
    pub fn spec(&self) -> CameraSpec {
        match &self.mode {
            CameraMode::Estimate => CameraSpec::Estimate(self.estimate.spec()),
            CameraMode::Pair => CameraSpec::Pair(self.camera),
            CameraMode::Calibrated(rig) => CameraSpec::Calibrated(*rig),
        }
    }

    /// The size of a view's image: the photo's, else twice the principal point.
    pub fn size(&self, view: View) -> [u32; 2] {
        let k = slot(view);
        self.sizes[k].unwrap_or_else(|| {
            let [cx, cy] = self.camera.principal_px[k];
            [
                (2.0 * cx).round().max(1.0) as u32,
                (2.0 * cy).round().max(1.0) as u32,
            ]
        })
    }
}
