//! # face-core
//!
//! Adapts a generic 3D head model to a person from a frontal and a profile
//! photo, after Sarris & Strintzis, "Three dimensional facial model
//! adaptation": feature points marked in both photos are triangulated with
//! a two-camera perspective model (eq. 1), the model is rotated, translated
//! and scaled onto them by Levenberg-Marquardt (eq. 2-4), and then each face
//! part is centred, aligned, stretched and moved back (eq. 5-9) while the
//! border nodes between parts follow by interpolation.
//!
//! Beyond the paper, a model that carries shape modes (the shipped head
//! does: 75 ICT-FaceKit identity modes) first fits the person's shape in
//! them, jointly with the pose and robust to a misplaced point (the identity
//! prior, [`prior`], [`adapt::Stage::Prior`]); the parts then act on what it
//! leaves. A model without modes adapts exactly as the paper's pipeline.
//!
//! ```
//! use face_core::{adapt, camera::{ProfileSide, Rig}, model::{Feature, Mesh, Model, Side}, Views};
//! use nalgebra::{Point2, Point3};
//!
//! // A toy "head": a tetrahedron whose four corners are feature nodes.
//! let corners = [[0.0, 0.0, 0.0], [4.0, 0.0, 0.0], [0.0, 5.0, 0.0], [0.0, 0.0, 3.0]];
//! let mesh = Mesh {
//!     positions: corners.iter().map(|c| Point3::new(c[0], c[1], c[2])).collect(),
//!     triangles: vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
//!     uvs: None,
//! };
//! let features = (0..4).map(|i| Feature { name: format!("f{i}"), vertex: i, side: Side::Mid, seen_in: Default::default() }).collect();
//! let model = Model::new(mesh, features, vec![]).unwrap();
//!
//! // The paper's rig, and the model seen 10% larger, moved in front of both cameras.
//! let rig = Rig::orthogonal_pair(2000.0, 100.0, [1000.0, 1000.0], [1000.0, 1000.0], ProfileSide::Right);
//! let place = |p: &Point3<f64>| Point3::new(100.0 + 1.1 * p.x, 1.1 * p.y, 100.0 + 1.1 * p.z);
//! let mut views = Views { rig, front: Default::default(), profile: Default::default(), landmarks: Default::default(), point_sd: Default::default() };
//! for (i, p) in model.mesh.positions.iter().enumerate() {
//!     views.front.insert(format!("f{i}"), rig.front.project(&place(p)).unwrap());
//!     views.profile.insert(format!("f{i}"), rig.profile.project(&place(p)).unwrap());
//! }
//! let result = adapt(&model, &views).unwrap();
//! assert!((result.rigid.pose.scale - 1.1).abs() < 1e-9);
//! assert!((result.vertices[1] - place(&model.mesh.positions[1])).norm() < 1e-6);
//! ```
#![warn(missing_docs)]
// `!(x > 0.0)` is how this crate rejects NaN together with non-positive values.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod adapt;
pub mod binding;
pub mod border;
pub mod calibrate;
pub mod camera;
pub mod expressions;
pub mod initial_marks;
pub mod io;
pub mod layout;
pub mod model;
pub mod modes;
pub mod parts;
pub mod prior;
pub mod rigid;
mod small_lm;
pub mod spline;
pub mod subdivide;
pub mod surface;
pub mod symmetry;
#[cfg(any(test, feature = "eval"))]
pub mod synthetic;
pub mod texture;
pub mod triangulate;

pub use adapt::{AdaptError, AdaptOptions, Adaptation, Stage, Views, adapt, adapt_with};
pub use model::Model;
