//! `face-app`: mark the feature points on a frontal and a profile photo and
//! watch the generic head adapt, live (Sarris & Strintzis).
//!
//! The state is split three ways (see ARCHITECTURE.md): the [`document`]
//! (photos, camera, marks; undone and saved), what is derived from it (the
//! adaptation), and transient UI state (zoom, selection). UI functions
//! return [`app::Command`]s, which [`app::FaceApp::run`] applies in one place.
//!
//! The document and its history work without a window:
//!
//! ```
//! use face_app::document::{CameraMode, Document, Mark, slot};
//! use face_app::edit::{Edit, History};
//! use face_core::camera::View;
//! use nalgebra::Point2;
//!
//! let mut history = History::new(Document::default());
//! let to = Point2::new(1002.0, 1517.5);
//! history.apply(Edit::Move { view: View::Front, name: "nose_tip".into(), to }, None);
//! assert_eq!(history.doc.marks[slot(View::Front)]["nose_tip"], Mark::At(to));
//! // A new document's cameras are estimated from the marks; an
//! // orthogonal pair gives them (what face_core::adapt::adapt takes).
//! assert!(history.doc.given_rig().is_none());
//! history.apply(Edit::Mode(CameraMode::Pair), None);
//! let views = history.doc.views(history.doc.given_rig().unwrap());
//! assert_eq!(views.front.len(), 1);
//! assert!(history.undo());
//! assert!(history.undo());
//! assert!(history.doc.marks[slot(View::Front)].is_empty());
//! ```
pub mod app;
pub mod document;
pub mod edit;
pub mod expressions;
pub mod file_prompt;
pub mod guide;
pub use face_core::initial_marks;
pub mod panels;
pub use face_detect::photo;
pub mod photo_view;
pub mod project;
pub mod viewport;
pub mod wireframe;

pub use app::{Command, FaceApp, Options};
