#!/usr/bin/env python3
"""Writes the tiny synthetic YOLO-head ONNX models used by crowdsort's detector tests.

No weights are fetched: every model is a handful of constant tensors. The main model,
`tiny_yolo.onnx`, has the Ultralytics YOLOv8 interface at a 64x64 input size:
input `images` [1, 3, 64, 64] f32 and output `output0` [1, 4 + 2, 6] (cx, cy, w, h in
letterbox pixels, then 2 class scores, for 6 anchors). The boxes and scores are constants
chosen to exercise decoding, per-class NMS, clipping and the confidence threshold, except the
class-0 score of anchor 0, which is the mean of the input tensor (so tests can check that the
pre-processed image reaches the model). Its `names` metadata is a Python dict repr, as
Ultralytics writes it. `tiny_dynamic.onnx` is the same with a dynamic batch and input size;
the other files break one rule each, for the error tests. `tiny_fails_dark.onnx` is
`tiny_yolo.onnx` whose last node, a Gather at an index computed from the input, fails inside
ONNX Runtime when the input's mean is at most 0.2 (a dark frame): a real runtime failure on
the frame a test chooses.

Usage: python3 scripts/make_tiny_onnx.py [OUT_DIR]   (default: assets/models)
Needs the `onnx` and `numpy` packages.
"""

import os
import sys

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

N = 6
# cx, cy, w, h per anchor (letterbox pixels of the 64x64 input).
BOXES = np.array(
    [
        [32, 33, 33, 10, 50, 60],  # cx
        [32, 32, 32, 10, 50, 4],  # cy
        [20, 20, 20, 8, 10, 16],  # w
        [20, 20, 20, 8, 10, 16],  # h
    ],
    dtype=np.float32,
)
# Class scores [C = 2, N]. Anchor 0 / class 0 gets the input mean added at run time.
SCORES = np.array(
    [
        [0.0, 0.9, 0.05, 0.3, 0.01, 0.6],
        [0.01, 0.01, 0.8, 0.01, 0.2, 0.01],
    ],
    dtype=np.float32,
)
NAMES = "{0: 'cat', 1: \"dog's\"}"


def build(input_name="images", input_shape=(1, 3, 64, 64), with_scores=True, fail_dark=False):
    boxes = numpy_helper.from_array(BOXES[None], "boxes")
    scores = numpy_helper.from_array(SCORES[None], "scores")
    mask = np.zeros((1, 2, N), dtype=np.float32)
    mask[0, 0, 0] = 1.0
    nodes = [
        helper.make_node("ReduceMean", [input_name], ["mean"], keepdims=0),
        helper.make_node("Mul", ["mask", "mean"], ["mean_at_0"]),
        helper.make_node("Add", ["scores", "mean_at_0"], ["live_scores"]),
    ]
    inits = []
    if with_scores and fail_dark:
        # The head gathered along its batch axis at index 0 for bright inputs and 99 for dark
        # ones (mean <= 0.2): out of bounds, an error inside ONNX Runtime's Gather that no
        # graph optimisation can remove, since the index depends on the input.
        nodes += [
            helper.make_node("Concat", ["boxes", "live_scores"], ["head"], axis=1),
            helper.make_node("LessOrEqual", ["mean", "dark_limit"], ["dark"]),
            helper.make_node("Cast", ["dark"], ["dark_i"], to=TensorProto.INT64),
            helper.make_node("Mul", ["dark_i", "far"], ["index"]),
            helper.make_node("Gather", ["head", "index"], ["output0"], axis=0),
        ]
        inits = [
            numpy_helper.from_array(np.array(0.2, dtype=np.float32), "dark_limit"),
            numpy_helper.from_array(np.array([99], dtype=np.int64), "far"),
        ]
        out_shape = [1, 4 + 2, N]
    elif with_scores:
        nodes.append(helper.make_node("Concat", ["boxes", "live_scores"], ["output0"], axis=1))
        out_shape = [1, 4 + 2, N]
    else:
        # A head without class scores: [1, 4, N] plus a dummy use of the input.
        nodes.append(helper.make_node("Add", ["boxes", "mean"], ["output0"]))
        out_shape = [1, 4, N]
    graph = helper.make_graph(
        nodes,
        "tiny_yolo",
        [helper.make_tensor_value_info(input_name, TensorProto.FLOAT, list(input_shape))],
        [helper.make_tensor_value_info("output0", TensorProto.FLOAT, out_shape)],
        initializer=[boxes, scores, numpy_helper.from_array(mask, "mask")] + inits,
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)], producer_name="crowdsort")
    model.ir_version = 8
    helper.set_model_props(model, {"names": NAMES, "imgsz": "[64, 64]", "task": "detect"})
    onnx.checker.check_model(model)
    return model


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else "assets/models"
    os.makedirs(out, exist_ok=True)
    models = {
        "tiny_yolo.onnx": build(),
        "tiny_bad_input_name.onnx": build(input_name="input"),
        "tiny_bad_input_rank.onnx": build(input_shape=(1, 3, 64)),
        "tiny_bad_output.onnx": build(with_scores=False),
        "tiny_dynamic.onnx": build(input_shape=("batch", 3, "height", "width")),
        "tiny_fails_dark.onnx": build(fail_dark=True),
    }
    for name, model in models.items():
        path = os.path.join(out, name)
        onnx.save(model, path)
        print(path, os.path.getsize(path), "bytes")


if __name__ == "__main__":
    main()
