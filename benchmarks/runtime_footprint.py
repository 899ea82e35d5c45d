"""Import time, load time and peak memory of the two ways to run a bundle, each in a fresh process.

    python benchmarks/runtime_footprint.py RUN_DIR [--repeats 3] [--runtime-python VENV/bin/python]

`onnx`: `surfclass.inference.onnx.load_onnx` on the bundle's exported `model.onnx` (exported first if
missing), the robot-side path that imports no PyTorch; `pytorch`: `surfclass.load`. Each figure is the
median over `--repeats` fresh processes; peak RSS is the process's high-water mark (VmHWM, Linux; ru_maxrss would carry
the parent's over `exec`). `--runtime-python` runs the `onnx` probe with another interpreter, e.g. that of a
virtual environment holding only `pip install 'surfclass[runtime]'`.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path

PROBE = """
import json, sys, time
started = time.perf_counter()
if sys.argv[1] == "onnx":
    from surfclass.inference.onnx import load_onnx as load
else:
    from surfclass import load
imported = time.perf_counter()
predictor = load(sys.argv[2])
loaded = time.perf_counter()
windows = predictor.predict_windows_proba(
    __import__("numpy").zeros((1, predictor.seq_len, len(predictor.feature_names)), "float32")
)
print(json.dumps({"import_s": imported - started, "load_s": loaded - imported,
                  "rss_mb": next(int(line.split()[1]) for line in open("/proc/self/status")
                                 if line.startswith("VmHWM")) / 1024,
                  "torch_loaded": "torch" in sys.modules}))
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("bundle", type=Path)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--runtime-python", default=sys.executable, help="the interpreter of the onnx probe")
    args = parser.parse_args()
    onnx_file = args.bundle / "model.onnx"
    if not onnx_file.is_file():
        from surfclass.inference.onnx import export_onnx

        export_onnx(args.bundle)
    targets = {"onnx": str(onnx_file), "pytorch": str(args.bundle)}
    interpreters = {"onnx": args.runtime_python, "pytorch": sys.executable}
    print("| path | import s | load s | peak RSS MB | PyTorch imported |")
    print("|---|---|---|---|---|")
    for path, target in targets.items():
        runs = [
            json.loads(
                subprocess.run(
                    [interpreters[path], "-c", PROBE, path, target], check=True, capture_output=True, text=True
                ).stdout
            )
            for _ in range(args.repeats)
        ]
        median = {key: statistics.median(r[key] for r in runs) for key in ("import_s", "load_s", "rss_mb")}
        print(
            f"| {path} | {median['import_s']:.2f} | {median['load_s']:.2f} | {median['rss_mb']:.0f} |"
            f" {runs[0]['torch_loaded']} |"
        )


if __name__ == "__main__":
    main()
