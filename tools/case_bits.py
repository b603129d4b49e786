"""Run every bundled case through the CLI at n = 160 with the code on PYTHONPATH (a checkout), and record or compare its npz arrays bit for bit: how a change is checked against another version.

    PYTHONPATH=<checkout> python tools/case_bits.py record|compare FILE.npz
"""
import os, subprocess, sys, tempfile, glob
import numpy as np
mode, path = sys.argv[1], sys.argv[2]
root = os.environ["PYTHONPATH"]
names = sorted(os.path.basename(p)[:-5] for p in glob.glob(os.path.join(root, "cases", "*.toml")))
got = {}
with tempfile.TemporaryDirectory() as d:
    for name in names:
        proc = subprocess.run([sys.executable, "-m", "sphsw_ti.cli", "run", name, "--n", "160", "--out", d],
                              capture_output=True, text=True)
        if proc.returncode != 0:
            print(name, "FAILED", proc.stderr.strip()[-300:]); continue
        with np.load(os.path.join(d, name + ".npz")) as z:
            for k in z.files:
                if z[k].dtype.kind in "fiu":
                    got[f"{name}/{k}"] = z[k]
        print(name, "ok", flush=True)
if mode == "record":
    np.savez(path, **got)
else:
    ref = np.load(path); same = diff = 0
    for k in sorted(set(ref.files) | set(got)):
        if k not in got or k not in ref.files:
            print("missing", k); diff += 1
        elif ref[k].shape == got[k].shape and np.array_equal(ref[k], got[k], equal_nan=True):
            same += 1
        else:
            a, b = ref[k], got[k]
            print("DIFF", k, a.shape, b.shape, np.nanmax(np.abs(a - b)) if a.shape == b.shape else "")
            diff += 1
    print(f"{same} same, {diff} different")
