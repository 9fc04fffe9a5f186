"""Runs an exported VMS policy with ONNX Runtime, the reference ONNX implementation that robot
runtimes use, for `actor/tests/export.rs`.

Usage: onnx_run.py MODEL.onnx INPUT.f32 ROWS COLS OUTPUT.f32 METADATA.json

INPUT.f32 holds ROWS x COLS little-endian float32 observations (row-major); OUTPUT.f32 receives
the model's first output as little-endian float32, and METADATA.json the model's metadata_props
as ONNX Runtime reads them. Exit status 3: onnxruntime or numpy is not installed here.
"""

import json
import sys

try:
    import numpy as np
    import onnxruntime as ort
except ImportError as e:  # the caller decides whether that is a skip or a failure
    print(f"onnx_run.py: {e}", file=sys.stderr)
    sys.exit(3)


def main(model, inp, rows, cols, out, meta):
    obs = np.fromfile(inp, dtype="<f4").reshape(int(rows), int(cols))
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = 1
    sess = ort.InferenceSession(model, opts, providers=["CPUExecutionProvider"])
    (inputs,) = sess.get_inputs()
    action = sess.run(None, {inputs.name: obs})[0]
    np.ascontiguousarray(action, dtype="<f4").tofile(out)
    with open(meta, "w") as f:
        json.dump(dict(sess.get_modelmeta().custom_metadata_map), f)


if __name__ == "__main__":
    main(*sys.argv[1:])
