"""Run the shared scenes on arch="vulkan" (its default sweep and loop) and save the states:
``python tests/vulkan_worker.py OUT.npz``. Exit code 3 when no Vulkan device starts."""
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))   # this checkout's package
import sphsw_ti  # noqa: E402
from scenes import RUNS, SCENES, run_scene  # noqa: E402

try:
    sphsw_ti.init("vulkan")
except ValueError as exc:
    print(exc)
    sys.exit(3)
out = {}
for name in SCENES:
    for label, options in RUNS.items():
        res = run_scene(name, arch="vulkan", **options)
        assert res["backend"] == "vulkan" and res["assembly"] == "particle" and res["loop"] == "parallel", res
        for k in ("h", "hu", "steps"):
            out[f"{name}_{label}_{k}"] = res[k]
np.savez(sys.argv[1], **out)
