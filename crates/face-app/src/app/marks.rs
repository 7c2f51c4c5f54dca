//! Where points start: the anchors a view waits for, and the layout of
//! every other point from them.
use face_core::camera::View;
use nalgebra::Point2;

use super::FaceApp;
use crate::document::{CameraMode, slot};
use crate::edit::Edit;
use crate::initial_marks::{Photo, anchors, laid_out, projected};

impl FaceApp {
    /// The next anchor to click in a view, with where to find it: while the
    /// view has a photo and no point but anchors, before its last anchor.
    pub fn next_anchor(&self, view: View) -> Option<(&'static str, &'static str)> {
        let doc = &self.history.doc;
        let marks = &doc.marks[slot(view)];
        let wanted = anchors(view, doc.camera.side);
        if doc.photos[slot(view)].is_none()
            || marks.keys().any(|n| !wanted.iter().any(|(a, _)| a == n))
        {
            return None;
        }
        wanted
            .iter()
            .find(|(a, _)| !marks.contains_key(*a))
            .copied()
    }

    /// Places the next anchor; the last one lays out the view's other points.
    pub(super) fn anchor(&mut self, view: View, to: Point2<f64>) {
        let Some((name, _)) = self.next_anchor(view) else {
            return;
        };
        let group = self.action();
        let name = name.to_string();
        self.history.apply(
            Edit::Move {
                view,
                name: name.clone(),
                to,
            },
            Some(group.clone()),
        );
        if self.next_anchor(view).is_none()
            && let Some(marks) = self.layout(view)
        {
            self.history
                .apply(Edit::Layout { view, marks }, Some(group));
            self.say(
                format!("Laid out the {view} points from the anchors: drag any that miss."),
                false,
            );
        }
        self.history.end_group();
        self.ui.selected = Some((view, name));
    }

    /// Places a view's unplaced points ("Place missing").
    pub(super) fn place_missing(&mut self, view: View) {
        if self.history.doc.photos[slot(view)].is_none() {
            return self.say(
                format!("Not placed: open the {view} photo first (points are placed on a photo)."),
                true,
            );
        }
        if let Some((_, how)) = self.next_anchor(view) {
            return self.say(
                format!("Click {how} first: the points are laid out from the anchors."),
                true,
            );
        }
        match self.layout(view) {
            Some(marks) => self.history.apply(Edit::Layout { view, marks }, None),
            None => self.say("Not placed: place two points of the view first.", true),
        }
    }

    /// Every expected point of a view: the adapted head's nodes through its
    /// camera where the view took part in an adaptation, else the head as a
    /// phone would photograph it, moved onto the view's placed points.
    fn layout(&self, view: View) -> Option<Vec<(String, Point2<f64>)>> {
        let doc = &self.history.doc;
        let model = &self.model.model;
        let size = doc.size(view);
        let focal_px = doc.estimate.focal_px[slot(view)]
            .or((doc.mode == CameraMode::Pair).then_some(doc.camera.focal_px))
            .unwrap_or_else(|| f64::from(size[0]).hypot(f64::from(size[1])));
        let photo = Photo {
            view,
            size,
            focal_px,
            side: doc.camera.side,
        };
        let placed = doc.placed(view);
        if let (Some(a), Some(rig)) = (self.adaptation(), self.derived.rig.as_ref())
            && placed.len() >= 6
        {
            return Some(projected(model, &a.vertices, rig, &photo));
        }
        let head: Vec<_> = match self.adaptation() {
            Some(a) => a.vertices.iter().map(|v| a.to_model_frame(v)).collect(),
            None => model.mesh.positions.clone(),
        };
        let to: Vec<(String, Point2<f64>)> = placed.into_iter().collect();
        laid_out(model, &head, &photo, &to)
    }
}
