//! Changes to the [`Document`] and their history (undo / redo).
use std::collections::BTreeMap;
use std::path::PathBuf;

use face_core::adapt::VertexMark;
use face_core::camera::View;
use face_core::io::views::PairCamera;
use nalgebra::Point2;

use crate::document::{CameraMode, Document, EstimateSetup, Mark, slot};

/// One change of the document.
#[derive(Clone, Debug, PartialEq)]
pub enum Edit {
    /// Put a feature at a pixel (placing it if it was not).
    Move {
        /// The photo.
        view: View,
        /// The feature.
        name: String,
        /// Where, in image pixels.
        to: Point2<f64>,
    },
    /// Put several features of one photo at new pixels.
    MoveMany {
        /// The photo.
        view: View,
        /// Feature -> pixel.
        marks: Vec<(String, Point2<f64>)>,
    },
    /// Forget a feature's mark in one photo: it is unplaced again.
    Remove {
        /// The photo.
        view: View,
        /// The feature.
        name: String,
    },
    /// Mark a feature as not visible in one photo.
    Hide {
        /// The photo.
        view: View,
        /// The feature.
        name: String,
    },
    /// New camera settings.
    Camera(PairCamera),
    /// A new way the cameras are known.
    Mode(CameraMode),
    /// New settings of the camera estimate.
    Estimate(EstimateSetup),
    /// A photo for a view, with its size.
    Photo {
        /// The photo.
        view: View,
        /// Its file.
        path: PathBuf,
        /// Its size in pixels.
        size: [u32; 2],
    },
    /// A photo's landmarks, from its detection.
    Landmarks {
        /// The photo.
        view: View,
        /// Its landmarks.
        landmarks: Vec<VertexMark>,
    },
    /// Where a detection put a photo's points, and their deviations there.
    FoundSd {
        /// The photo.
        view: View,
        /// Feature -> pixel and standard deviation, pixels.
        sd: BTreeMap<String, (Point2<f64>, f64)>,
    },
    /// Place the given unplaced features.
    Layout {
        /// The photo.
        view: View,
        /// Feature -> pixel.
        marks: Vec<(String, Point2<f64>)>,
    },
}

impl Edit {
    /// Applies the edit.
    pub fn apply(self, doc: &mut Document) {
        match self {
            Edit::Move { view, name, to } => {
                doc.marks[slot(view)].insert(name, Mark::At(to));
            }
            Edit::MoveMany { view, marks } => {
                let m = &mut doc.marks[slot(view)];
                for (name, p) in marks {
                    m.insert(name, Mark::At(p));
                }
            }
            Edit::Remove { view, name } => {
                doc.marks[slot(view)].remove(&name);
            }
            Edit::Hide { view, name } => {
                doc.marks[slot(view)].insert(name, Mark::Hidden);
            }
            Edit::Camera(camera) => doc.camera = camera,
            Edit::Mode(mode) => doc.mode = mode,
            Edit::Estimate(setup) => doc.estimate = setup,
            Edit::Photo { view, path, size } => {
                let k = slot(view);
                doc.photos[k] = Some(path);
                doc.sizes[k] = Some(size);
                // Another photo: the old one's landmarks are not on it.
                doc.landmarks[k].clear();
                doc.found_sd[k].clear();
            }
            Edit::Landmarks { view, landmarks } => doc.landmarks[slot(view)] = landmarks,
            Edit::FoundSd { view, sd } => doc.found_sd[slot(view)] = sd,
            Edit::Layout { view, marks } => place(doc, view, marks),
        }
    }
}

fn place(doc: &mut Document, view: View, marks: Vec<(String, Point2<f64>)>) {
    let m = &mut doc.marks[slot(view)];
    for (name, p) in marks {
        m.entry(name).or_insert(Mark::At(p));
    }
}

/// Which edits undo as one step: consecutive edits of the same group.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Group {
    /// One mouse drag (numbered: the next drag is another step).
    Drag(u64),
    /// A run of camera settings (one drag of a number).
    Camera,
    /// A run of wheel scalings of a view's points.
    Scale(View),
    /// A run of arrow-key nudges of one point.
    Nudge(View, String),
    /// One user action made of several edits (numbered).
    Action(u64),
}

/// The document with its undo and redo stacks. Edits that share a
/// [`Group`] undo as one.
#[derive(Default)]
pub struct History {
    /// The current document.
    pub doc: Document,
    undo: Vec<Document>,
    redo: Vec<Document>,
    group: Option<Group>,
    /// Bumped by every change, undo and redo included.
    pub version: u64,
}

impl History {
    /// A history starting at `doc`.
    pub fn new(doc: Document) -> History {
        History {
            doc,
            ..Default::default()
        }
    }

    /// Applies `edit`; an edit in the same `group` as the previous one
    /// joins its undo step. An edit that changes nothing records nothing.
    pub fn apply(&mut self, edit: Edit, group: Option<Group>) {
        let before = self.doc.clone();
        edit.apply(&mut self.doc);
        if self.doc == before {
            return;
        }
        if group.is_none() || group != self.group {
            self.undo.push(before);
        }
        self.group = group;
        self.redo.clear();
        self.version += 1;
    }

    /// Closes the current group: the next edit starts a new undo step. A
    /// group that ends where it began (a point dragged away and back) is
    /// no step.
    pub fn end_group(&mut self) {
        if self.group.take().is_some() && self.undo.last() == Some(&self.doc) {
            self.undo.pop();
        }
    }

    /// Whether a drag's edits are coming in (its group is open).
    pub fn dragging(&self) -> bool {
        matches!(self.group, Some(Group::Drag(_)))
    }

    /// Steps back; false when there is nothing to undo.
    pub fn undo(&mut self) -> bool {
        let Some(prev) = self.undo.pop() else {
            return false;
        };
        self.redo.push(std::mem::replace(&mut self.doc, prev));
        self.group = None;
        self.version += 1;
        true
    }

    /// Steps forward again; false when there is nothing to redo.
    pub fn redo(&mut self) -> bool {
        let Some(next) = self.redo.pop() else {
            return false;
        };
        self.undo.push(std::mem::replace(&mut self.doc, next));
        self.group = None;
        self.version += 1;
        true
    }

    /// Whether there is something to undo / redo.
    pub fn can_undo(&self) -> bool {
        !self.undo.is_empty()
    }

    /// See [`History::can_undo`].
    pub fn can_redo(&self) -> bool {
        !self.redo.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mv(x: f64) -> Edit {
        Edit::Move {
            view: View::Front,
            name: "nose_tip".into(),
            to: Point2::new(x, 1.0),
        }
    }

    fn at(h: &History) -> Option<Mark> {
        h.doc.marks[0].get("nose_tip").copied()
    }

    #[test]
    fn a_drag_undoes_as_one_step_and_redo_restores_it() {
        let mut h = History::default();
        h.apply(mv(1.0), None);
        for x in 2..10 {
            h.apply(mv(x as f64), Some(Group::Drag(7)));
        }
        h.end_group();
        h.apply(mv(20.0), None);
        assert_eq!(at(&h), Some(Mark::At(Point2::new(20.0, 1.0))));
        assert!(h.undo());
        assert_eq!(at(&h), Some(Mark::At(Point2::new(9.0, 1.0))));
        assert!(h.undo());
        assert_eq!(at(&h), Some(Mark::At(Point2::new(1.0, 1.0))));
        assert!(h.undo());
        assert_eq!(at(&h), None);
        assert!(!h.undo());
        assert!(h.redo() && h.redo());
        assert_eq!(at(&h), Some(Mark::At(Point2::new(9.0, 1.0))));
        h.apply(mv(5.0), None);
        assert!(!h.can_redo(), "a new edit drops the redo stack");
    }

    #[test]
    fn a_drag_that_ends_where_it_began_is_no_step() {
        let mut h = History::default();
        h.apply(mv(1.0), None);
        for x in [2.0, 3.0, 1.0] {
            h.apply(mv(x), Some(Group::Drag(8)));
        }
        h.end_group();
        assert!(h.undo());
        assert_eq!(at(&h), None, "the undo took the first edit back");
        assert!(!h.can_undo());
    }

    #[test]
    fn an_edit_that_changes_nothing_is_not_recorded() {
        let mut h = History::default();
        h.apply(mv(1.0), None);
        let v = h.version;
        h.apply(mv(1.0), None);
        assert_eq!(h.version, v);
        assert!(h.undo());
        assert!(!h.can_undo());
    }

    #[test]
    fn layout_places_only_unplaced_features() {
        let mut h = History::default();
        h.apply(mv(1.0), None);
        h.apply(
            Edit::Layout {
                view: View::Front,
                marks: vec![
                    ("nose_tip".into(), Point2::new(5.0, 5.0)),
                    ("chin".into(), Point2::new(6.0, 6.0)),
                ],
            },
            None,
        );
        assert_eq!(at(&h), Some(Mark::At(Point2::new(1.0, 1.0))));
        assert_eq!(h.doc.marks[0].len(), 2);
    }
}
