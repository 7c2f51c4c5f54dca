#!/usr/bin/env python3
"""Makes the reference outputs that face-detect's tract route is tested against.

Runs MediaPipe's two face models in Google's own TFLite interpreter (LiteRT:
`pip install ai-edge-litert numpy pillow`) on two committed input images and
writes what they output as little-endian f32. Run once from the repository
root with ../shared beside it; the outputs are committed.

    python3 scripts/mediapipe_reference.py
"""
import pathlib
import numpy as np
from PIL import Image
from ai_edge_litert.interpreter import Interpreter

ROOT = pathlib.Path(__file__).resolve().parent.parent
MODELS = ROOT.parent / "shared" / "data" / "mediapipe"
OUT = ROOT / "crates" / "face-detect" / "tests" / "reference"


def inputs():
    """The detector's 128x128 and the landmarks' 192x192 input, made from the
    example person's frontal photo (the project's own render) the first time."""
    photo = Image.open(ROOT / "assets" / "examples" / "phone-1" / "front.jpg").convert("RGB")
    det, lmk = OUT / "detector_input.png", OUT / "landmark_input.png"
    if not det.exists():
        w, h = photo.size
        side = min(w, h)
        top = (h - side) // 2
        photo.crop((0, top, side, top + side)).resize((128, 128), Image.BILINEAR).save(det)
    if not lmk.exists():
        photo.crop((450, 550, 1950, 2050)).resize((192, 192), Image.BILINEAR).save(lmk)
    return np.asarray(Image.open(det), np.float32), np.asarray(Image.open(lmk), np.float32)


def run(model, tensor):
    it = Interpreter(model_path=str(MODELS / model))
    it.allocate_tensors()
    it.set_tensor(it.get_input_details()[0]["index"], tensor[None])
    it.invoke()
    return [it.get_tensor(d["index"]).astype("<f4") for d in it.get_output_details()]


def main():
    OUT.mkdir(parents=True, exist_ok=True)
    det, lmk = inputs()
    regressors, scores = run("face_detection_short_range.tflite", det / 127.5 - 1.0)
    landmarks, presence = run("face_landmark.tflite", lmk / 255.0)
    regressors.tofile(OUT / "detector_regressors.f32")
    scores.tofile(OUT / "detector_scores.f32")
    np.concatenate([landmarks.ravel(), presence.ravel()]).tofile(OUT / "landmark_output.f32")
    print("best detector logit", scores.max(), "face presence logit", presence.ravel()[0])


main()
