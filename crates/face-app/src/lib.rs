//! `face-app`: mark the feature points on a frontal and a profile photo and
//! watch the generic head adapt, live (Sarris & Strintzis).
//!
//! The state is split three ways (see ARCHITECTURE.md): the [`document`]
//! (photos, camera, marks; undone and saved), what is derived from it (the
//! adaptation), and transient UI state (zoom, selection). UI functions
//! return [`app::Command`]s, which [`app::FaceApp::run`] applies in one place.
pub mod app;
pub mod document;
pub mod edit;
pub mod layout;
pub mod panels;
pub mod photo;
pub mod photo_view;
pub mod project;
pub mod viewport;
pub mod wireframe;

pub use app::{Command, FaceApp, Options};
