//! What faceadapt ships, embedded: the generic head (`ict-head/`, made by
//! `cargo run -p xtask -- assets` from ICT-FaceKit, MIT, whose notice is
//! `ict-head/LICENSE-ICT-FaceKit.txt`) and the feature vocabulary. A crate
//! of its own so that `face-core` packages without reaching outside itself.

/// The head's `face-model/1` definition.
pub const HEAD_TOML: &str = include_str!("../ict-head/head.toml");
/// The head's mesh (OBJ, in cm).
pub const HEAD_OBJ: &str = include_str!("../ict-head/head.obj");
/// The head's identity modes (`face-modes/1`).
pub const HEAD_MODES: &[u8] = include_bytes!("../ict-head/identity.modes");
/// The head's expressions (`face-modes/1`): ICT-FaceKit's 53, named in
/// `head.toml` as ARKit's blendshapes.
pub const HEAD_EXPRESSIONS: &[u8] = include_bytes!("../ict-head/expressions.modes");
/// The head's border weights, prepared (`face-prepared/1`: face-core's
/// `io::prepared`).
pub const HEAD_PREPARED: &[u8] = include_bytes!("../ict-head/head.prepared");
/// The feature vocabulary: the names a definition and a views file use.
pub const VOCABULARY: &str = include_str!("../vocabulary.toml");
/// MediaPipe's short-range face detector (BlazeFace, TFLite; Apache-2.0,
/// `mediapipe/LICENSE`).
pub const FACE_DETECTOR: &[u8] = include_bytes!("../mediapipe/face_detection_short_range.tflite");
/// MediaPipe's 468-point face landmark model (TFLite; Apache-2.0,
/// `mediapipe/LICENSE`).
pub const FACE_LANDMARKS: &[u8] = include_bytes!("../mediapipe/face_landmark.tflite");
