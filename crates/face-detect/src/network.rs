//! MediaPipe's two face networks, read from the shipped TFLite files by
//! tract and run on the CPU. Each is read and optimised once per process.
use std::sync::OnceLock;

use tract_tflite::prelude::*;

/// One network, ready to run.
pub struct Network {
    plan: std::sync::Arc<TypedSimplePlan>,
    side: usize,
}

/// Why a network could not be used.
#[derive(Debug, thiserror::Error)]
#[error("the {name} network: {message}")]
pub struct NetworkError {
    name: &'static str,
    message: String,
}

impl Network {
    /// Reads a TFLite model whose input is `1 x side x side x 3` float.
    fn read(name: &'static str, bytes: &[u8], side: usize) -> Result<Network, NetworkError> {
        let fail = |e: TractError| NetworkError {
            name,
            message: format!("{e:#}"),
        };
        let plan = tract_tflite::tflite()
            .model_for_read(&mut &bytes[..])
            .and_then(|m| m.into_optimized())
            .and_then(|m| m.into_runnable())
            .map_err(fail)?;
        Ok(Network { plan, side })
    }

    /// The input's width and height in pixels.
    pub fn side(&self) -> usize {
        self.side
    }

    /// Runs on an input of `side * side * 3` floats (rows of RGB) and
    /// returns each output, flattened.
    pub fn run(&self, input: Vec<f32>) -> Result<Vec<Vec<f32>>, NetworkError> {
        let fail = |e: TractError| NetworkError {
            name: "face",
            message: format!("{e:#}"),
        };
        let tensor = Tensor::from_shape(&[1, self.side, self.side, 3], &input).map_err(fail)?;
        let outputs = self.plan.run(tvec!(tensor.into_tvalue())).map_err(fail)?;
        outputs
            .iter()
            .map(|t| {
                let plain = t.try_as_plain_ram().map_err(fail)?;
                Ok(plain.as_slice::<f32>().map_err(fail)?.to_vec())
            })
            .collect()
    }
}

/// The short-range face detector (128 x 128 input; outputs 896 x 16 box
/// regressors and 896 scores as logits).
pub fn detector() -> Result<&'static Network, NetworkError> {
    static NET: OnceLock<Result<Network, String>> = OnceLock::new();
    shared(&NET, "face detector", faceadapt_assets::FACE_DETECTOR, 128)
}

/// The 468-point face landmark network (192 x 192 input; outputs 468 x 3
/// crop coordinates and a face-presence logit).
pub fn landmarks() -> Result<&'static Network, NetworkError> {
    static NET: OnceLock<Result<Network, String>> = OnceLock::new();
    shared(&NET, "face landmark", faceadapt_assets::FACE_LANDMARKS, 192)
}

fn shared(
    cell: &'static OnceLock<Result<Network, String>>,
    name: &'static str,
    bytes: &[u8],
    side: usize,
) -> Result<&'static Network, NetworkError> {
    cell.get_or_init(|| Network::read(name, bytes, side).map_err(|e| e.message))
        .as_ref()
        .map_err(|message| NetworkError {
            name,
            message: message.clone(),
        })
}
