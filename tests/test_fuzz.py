"""Seeded fuzz of every input surface (issue 25): the ``sphsw`` command (in process), the case
loader (TOML case files and their CSV/.npz beds) and the API (``Simulation``, ``Ensemble``, their
methods and callbacks).

Each input is a valid one mutated with ``numpy.random.default_rng(SEED)``: wrong types
(booleans, strings, bytes where numbers go), huge, negative, NaN and infinite values, huge
counts (``n``, frames, gauge samples, members), unknown keys, code without ``--allow-code``,
broken bed files (ragged rows, a BOM, random bytes, wrong columns, a million rows). A bad input
must be refused the way a user can read: the command exits 2 with exactly one stderr line
``sphsw: ...`` and no traceback, writing nothing; the API raises a ``ValueError`` or ``TypeError``
with a one-line message naming the parameter. No input may start a run: building a solver
raises ``ReachedBuild`` (an input that gets there is valid and is only counted), so no kernel
compiles except for the two scenes the method calls need. The process's peak memory may not
grow by 1 GB over the whole fuzz.
"""
from __future__ import annotations

import copy
import io
import itertools
import json
import math
import os
import re
import resource
import tomllib
import zipfile
from pathlib import Path

import numpy as np
import pytest

import sphsw_ti
from sphsw_ti import TimeSeries
from sphsw_ti.cli import commands as cli
from sphsw_ti.io import cases
from sphsw_ti.runtime.pool import FieldPool

SEED = int(os.environ.get("SPHSW_FUZZ_SEED", 25))      # another seed explores other inputs
NAN, INF = float("nan"), float("inf")
COUNTS = {"valid": 0, "refused": 0}
START_RSS = []       # ru_maxrss (kB) when the fuzz starts


class ReachedBuild(Exception):
    """Raised where a solver's fields would be acquired: the input passed every check."""


@pytest.fixture(autouse=True)
def no_build(monkeypatch):
    """No input of the fuzz may start a run (or compile a kernel) unless the test builds its
    scene itself: acquiring fields (``Simulation``, ``Ensemble``) and running or connecting a
    sweep raise ``ReachedBuild``."""
    from sphsw_ti.study import sweep as study
    if not START_RSS:
        START_RSS.append(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)

    def refuse(*args, **kwargs):
        raise ReachedBuild

    monkeypatch.setattr(FieldPool, "acquire", refuse)
    monkeypatch.setattr(study, "run_sweep", refuse)
    monkeypatch.setattr(study, "connect", refuse)
    return monkeypatch


# ---------------------------------------------------------------------------- TOML writing
def toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(v)


def toml_text(data: dict) -> str:
    lines = [f"{json.dumps(k)} = {toml_value(v)}" for k, v in data.items() if not isinstance(v, dict)]
    for k, v in data.items():
        if isinstance(v, dict):
            lines.append(f"[{json.dumps(k)}]")
            lines += [f"{json.dumps(kk)} = {toml_value(vv)}" for kk, vv in v.items()]
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------- mutation
# what a mutation puts where a value was: wrong types, extreme and non-finite numbers
CASE_BAD = [True, False, "1.0", "b'\\x01'", "", "nan", [], [1.0, 2.0], [[0.0, "a"]], {}, {"a": 1},
            NAN, INF, -INF, -1, 0, -1.5, 1e308, -1e308, 10 ** 19, 10 ** 30, 5e-324, 1e-300, 1.5]
HUGE = {("n",): [10 ** 9, 200_000_001, 50_000_000, 10 ** 30],
        ("gauges", "every"): [1e-9, 1e-300, 5e-324],
        ("gauges", "every_steps"): [0, -1, 10 ** 30, 1.5],
        ("t_end",): [1e308, 1e300],
        ("output_times",): [[0.001 * k for k in range(1, 101)]]}
CODE = ["os:_exit", "os:system", "subprocess:run", "builtins:exec", "sphsw_ti.io.problems:dam_break",
        ":", "os:", ":_exit"]


def seeds(csv_name: str, table_name: str = "hydro.csv") -> list[dict]:
    """Valid tiny cases, one per family: walls, an inflow table, a measured bed with gauges,
    sources, an inflow hydrograph file."""
    return [
        {"description": "dam", "problem": "dam_break", "n": 50, "t_end": 0.1, "domain": [0.0, 50.0],
         "output_times": [0.05, 0.1], "bc": ["wall", "wall"],
         "parameters": {"h_left": 2.0, "h_right": 1.0}, "solver": {"order": 1, "cfl": 0.5}},
        {"description": "bump", "problem": "bump_flow", "n": 50, "t_end": 0.1,
         "bc": [{"discharge": [[0.0, 4.42], [1.0, 4.42]]}, {"height": 2.0}],
         "parameters": {"q": 4.42, "h_out": 2.0}, "solver": {"flux": "rusanov", "kappa": 2.0}},
        {"description": "bed", "problem": "open_channel", "n": 50, "t_end": 0.1, "domain": [0.0, 10.0],
         "bc": ["transmissive", "transmissive"], "parameters": {"depth": 1.0},
         "topography": {"file": csv_name}, "gauges": {"x": [1.0, 5.0], "every": 0.05}},
        {"description": "rain", "problem": "rain_on_slope", "n": 50, "t_end": 0.1,
         "friction": {"manning": 0.033}, "rain": 5e-4, "infiltration": 1e-5,
         "parameters": {"rate": 5e-4, "slope": 0.05}, "gauges": {"x": [50.0], "every_steps": 2}},
        {"description": "flood", "problem": "open_channel", "n": 50, "t_end": 0.1,
         "domain": [0.0, 10.0], "bc": [{"discharge": table_name}, {"height": 1.0}]},
    ]


def paths_of(data, prefix=()):
    """Every key path of a nested dict/list (tables, values, list elements)."""
    items = data.items() if isinstance(data, dict) else enumerate(data) if isinstance(data, list) else ()
    for k, v in items:
        yield prefix + (k,)
        yield from paths_of(v, prefix + (k,))


def _parent(data, path):
    for k in path[:-1]:
        data = data[k]
    return data


def mutate_case(rng, data: dict) -> list:
    """Mutate ``data`` in place 1-3 times; returns the key paths touched."""
    touched = []
    for _ in range(int(rng.integers(1, 4))):
        kind = rng.choice(["value", "value", "value", "delete", "unknown", "code", "huge", "table"])
        paths = list(paths_of(data))
        if kind == "value" and paths:
            path = paths[int(rng.integers(len(paths)))]
            value = CASE_BAD[int(rng.integers(len(CASE_BAD)))]
            _parent(data, path)[path[-1]] = value
            if isinstance(value, dict):         # its keys are what a message may name
                path = path + tuple(value)
        elif kind == "delete" and paths:
            path = paths[int(rng.integers(len(paths)))]
            parent = _parent(data, path)
            if isinstance(parent, dict):
                del parent[path[-1]]
            else:
                parent.pop(path[-1])
        elif kind == "unknown":
            tables = [()] + [p for p in paths if isinstance(_parent(data, p + ("x",)), dict)
                             and isinstance(_parent(data, p)[p[-1]], dict)]
            path = tables[int(rng.integers(len(tables)))] + ("colour",)
            _parent(data, path)[path[-1]] = 1
        elif kind == "code":
            path = ("problem",)
            data["problem"] = CODE[int(rng.integers(len(CODE)))]
        elif kind == "huge":
            path = list(HUGE)[int(rng.integers(len(HUGE)))]
            if path[0] == "gauges" and not isinstance(data.get("gauges"), dict):
                data["gauges"] = {"x": [1.0]}
            values = HUGE[path]
            _parent(data, path)[path[-1]] = values[int(rng.integers(len(values)))]
            if path == ("output_times",):       # 100 states of 1e6 particles: 5 GB
                data.update(n=1_000_000, t_end=0.1)
                touched.append(("n",))
        else:       # a table where a value goes, or a value where a table goes
            path = (["solver", "parameters", "gauges", "topography", "bc", "friction", "domain"]
                    [int(rng.integers(7))],)
            data[path[0]] = [5, "x", {"file": 5}, [{"discharge": {}}], {"x": "1"}, {}][int(rng.integers(6))]
        touched.append(path)
    return touched


def csv_bed(rng) -> tuple[bytes, str]:
    """A bed file for the ``open_channel`` seed: valid (``x,Z,h``, 60 rows over [-1, 11]), or
    broken one way; returns its bytes and what was done."""
    x = np.linspace(-1.0, 11.0, 60)
    rows = [[f"{v:.6g}", f"{0.1 * np.sin(v):.6g}", "1.0"] for v in x]
    header = ["x", "Z", "h"]
    kind = rng.choice(["valid", "bom", "ragged", "extra", "bytes", "insert_bytes", "header",
                       "duplicate", "missing_z", "h_and_H", "numeric_header", "cell", "order",
                       "negative_h", "nul", "latin1", "crlf", "empty", "only_header", "quoted"])
    k = int(rng.integers(len(rows)))
    if kind == "ragged":
        rows[k] = rows[k][:int(rng.integers(0, 3))]
    elif kind == "extra":
        rows[k] = rows[k] + ["1"] * int(rng.integers(1, 4))
    elif kind == "header":
        header = ["x", rng.choice(["Y", "z", " ", "Z;h", "zz"]), "h"]
    elif kind == "duplicate":
        header = ["x", "x", "h"]
    elif kind == "missing_z":
        header = ["x", "h", "hu"]
    elif kind == "h_and_H":
        header, rows = ["x", "Z", "h", "H"], [r + ["1.0"] for r in rows]
    elif kind == "numeric_header":
        header = ["0", "0", "1"]
    elif kind == "cell":
        rows[k][int(rng.integers(3))] = rng.choice(["nan", "inf", "", "a", "1,0", "1e999", "0x10", "True"])
    elif kind == "order":
        rows[k], rows[k - 1] = rows[k - 1], rows[k]
    elif kind == "negative_h":
        rows[k][2] = "-0.5"
    elif kind == "quoted":
        rows[k][1] = '"0.5"'
    return as_bytes(rng, kind, header, rows), kind


def as_bytes(rng, kind, header, rows) -> bytes:
    """A CSV file of ``header`` and ``rows``, broken at the byte level by ``kind`` (the kinds
    of ``csv_bed`` and ``csv_table`` that are not about the rows)."""
    text = ",".join(header) + "\n" + "\n".join(",".join(r) for r in rows) + "\n"
    text = {"empty": "", "only_header": ",".join(header) + "\n"}.get(kind, text)
    data = text.encode()
    if kind == "bom":
        data = b"\xef\xbb\xbf" + data
    elif kind == "bytes":
        data = rng.bytes(int(rng.integers(1, 4000)))
    elif kind == "insert_bytes":
        at = int(rng.integers(len(data)))
        data = data[:at] + rng.bytes(int(rng.integers(1, 40))) + data[at:]
    elif kind == "nul":
        data = data.replace(b",", b",\x00", 1)
    elif kind == "latin1":
        data = ("# r\u00e9sum\u00e9\n" + text).encode("latin-1")
    elif kind == "crlf":
        data = data.replace(b"\n", b"\r\n")
    elif kind == "quote":       # an unclosed quote: the rest of the file is one 200 kB field
        data = (",".join(header) + '\n"' + "0" * 200_000 + "\n1,1\n").encode()
    return data


def million_rows(bad: bool) -> bytes:
    """A bed of 1e6 rows over [-1, 11] (valid), or with a short row at its end."""
    x = np.linspace(-1.0, 11.0, 1_000_000)
    body = "\n".join(f"{v:.9f},0,1" for v in x) + ("\n11.5,0" if bad else "")
    return ("x,Z,h\n" + body + "\n").encode()


MILLION = {7: False, 8: True}        # the inputs that get a million-row bed (bad: a short last row)


def csv_table(rng) -> tuple[bytes, str]:
    """A boundary table file (``t,q`` rows) for the hydrograph seed: valid, or broken."""
    rows = [[f"{t:g}", f"{1.0 + 0.1 * t:g}"] for t in np.linspace(0.0, 1.0, 11)]
    kind = rng.choice(["valid", "ragged", "cell", "bytes", "nul", "quote", "only_header",
                       "latin1", "huge_value", "empty", "bom", "insert_bytes", "crlf"])
    k = int(rng.integers(len(rows)))
    if kind == "ragged":
        rows[k] = rows[k] + ["1"]
    elif kind == "cell":
        rows[k][int(rng.integers(2))] = rng.choice(["nan", "inf", "a", "", "1e999"])
    elif kind == "huge_value":
        rows[k][1] = "1e300"
    return as_bytes(rng, kind, ["t", "q"], rows), kind


def npz_bed(rng) -> tuple[bytes, str]:
    """A broken ``.npz`` bed: random bytes, a zip that is no npz, arrays of the wrong kind."""
    kind = rng.choice(["bytes", "zip", "2d", "strings", "objects", "short", "nan", "empty"])
    if kind == "bytes":
        return b"PK\x03\x04" + rng.bytes(int(rng.integers(0, 500))), kind
    buf = io.BytesIO()
    if kind == "zip":
        with zipfile.ZipFile(buf, "w") as z:
            z.writestr("x.npy", rng.bytes(64))
        return buf.getvalue(), kind
    x = np.linspace(-1.0, 11.0, 20)
    arrays = {"2d": dict(x=x, Z=np.zeros((20, 2))), "strings": dict(x=x, Z=np.array(["a"] * 20)),
              "objects": dict(x=x, Z=np.array([None] * 20, dtype=object)),
              "short": dict(x=x, Z=np.zeros(3)), "nan": dict(x=x, Z=np.full(20, NAN)),
              "empty": dict(x=np.zeros(0), Z=np.zeros(0))}[kind]
    np.savez(buf, **arrays)
    return buf.getvalue(), kind


# ---------------------------------------------------------------------------- checks
def tree(root: Path) -> list:
    return sorted(str(p.relative_to(root)) for p in root.rglob("*"))


def names_any(message: str, names) -> bool:
    """The message names one of ``names`` (as a word)."""
    names = {str(n) for n in names} | {str(n)[:-1] for n in names if str(n).endswith("s")}
    return any(re.search(rf"(?<![A-Za-z_]){re.escape(n)}(?![A-Za-z_])", message) for n in names)


def call_cli(argv, root: Path, capsys) -> tuple:
    """``(outcome, problem)`` of ``sphsw argv`` in process: ``"valid"`` (it got as far as
    building a solver), ``"refused"``, or a problem found."""
    before = tree(root)
    capsys.readouterr()
    try:
        rc = cli.main([str(a) for a in argv])
    except ReachedBuild:
        rc = "valid"
    except SystemExit as exc:
        rc = exc.code
    except BaseException as exc:  # noqa: BLE001 - what escapes is what the fuzz looks for
        out = capsys.readouterr()
        return None, f"escaped {type(exc).__name__}: {exc} (stderr {out.err!r})"
    out = capsys.readouterr()
    after = tree(root)
    if after != before:
        return None, f"left files {sorted(set(after) - set(before))} (rc {rc})"
    if rc == "valid":
        return "valid", None
    lines = out.err.splitlines()
    if rc != 2:
        return None, f"exit {rc!r}, stderr {out.err!r}"
    if len(lines) != 1 or not lines[0].startswith("sphsw: ") or "Traceback" in out.err:
        return None, f"stderr is not one 'sphsw: ' line: {out.err!r}"
    return "refused", None


def api_error(call, names) -> tuple:
    """``(outcome, problem)`` of an API call that should refuse a bad input naming one of
    ``names`` (``"valid"`` where it got as far as building)."""
    try:
        call()
    except ReachedBuild:
        return "valid", None
    except (ValueError, TypeError) as exc:
        text = str(exc)
        if not text or "\n" in text:
            return None, f"{type(exc).__name__} message not one line: {text!r}"
        if not names_any(text, names):
            return None, f"message does not name {list(names)}: {text!r}"
        return "refused", None
    except BaseException as exc:  # noqa: BLE001
        return None, f"raised {type(exc).__name__}: {exc}"
    return "accepted", None


def report(problems, label):
    COUNTS["problems"] = COUNTS.get("problems", 0) + len(problems)
    assert not problems, f"{len(problems)} {label} inputs mishandled:\n" + "\n".join(problems[:25])


def tally(outcome):
    COUNTS[outcome] = COUNTS.get(outcome, 0) + 1


# ---------------------------------------------------------------------------- the fuzz
@pytest.mark.heavy
def test_case_files_and_beds(tmp_path, capsys, monkeypatch):
    """Mutated case files (and beds): ``cases.load`` refuses with a one-line ``CaseError``
    naming a key it touched, and ``sphsw run`` refuses it with exit 2 and one line, leaving
    no file."""
    rng = np.random.default_rng(SEED)
    root = tmp_path / "work"
    root.mkdir()
    monkeypatch.chdir(root)
    bundled = [tomllib.loads(p.read_text()) for p in cases.bundled()]      # seeds too
    for p in cases.bundled_root().iterdir():
        if p.name.endswith(".csv"):
            (root / p.name).write_bytes(p.read_bytes())
    problems = []
    for k in range(160):
        bed = f"bed_{k}.npz" if k % 9 == 3 else f"bed_{k}.csv"
        table = f"hydro_{k}.csv"
        family = seeds(bed, table) + [copy.deepcopy(b) for b in bundled]
        data = family[2 if k in MILLION else int(rng.integers(len(family)))]
        touched = mutate_case(rng, data) if rng.random() < 0.8 and k not in MILLION else []
        if k in MILLION:
            content, kind = million_rows(MILLION[k]), "million_bad" if MILLION[k] else "valid"
            (root / bed).write_bytes(content)
            if MILLION[k]:
                touched.append(("topography", kind))
        elif isinstance(data.get("topography"), dict) and data["topography"].get("file") == bed:
            content, kind = (npz_bed if bed.endswith(".npz") else csv_bed)(rng)
            (root / bed).write_bytes(content)
            if kind != "valid":
                touched.append(("topography", kind))
        bc = data.get("bc")
        if isinstance(bc, list) and bc and isinstance(bc[0], dict) and bc[0].get("discharge") == table:
            content, kind = csv_table(rng)
            (root / table).write_bytes(content)
            if kind not in ("valid", "bom", "crlf"):
                touched.append(("bc", kind))
        case = root / f"case_{k}.toml"
        case.write_text(toml_text(data))
        names = {n for path in touched for n in path if isinstance(n, str)} | {"TOML"}
        try:
            cases.load(case)
            loaded = True
        except cases.CaseError as exc:
            loaded = False
            text = str(exc)
            if "\n" in text or not names_any(text, names):
                problems.append(f"case {k} {touched}: CaseError not one line naming {sorted(names)}: "
                                f"{text!r}")
        except Exception as exc:  # noqa: BLE001
            problems.append(f"case {k} {touched}: cases.load raised {type(exc).__name__}: {exc}")
            continue
        outcome, problem = call_cli(["run", case, "--out", root / f"out_{k}", "--no-progress"],
                                    root, capsys)
        if problem:
            problems.append(f"case {k} {touched}: sphsw run: {problem}")
        elif not loaded and outcome != "refused":
            problems.append(f"case {k} {touched}: cases.load refused it but sphsw run {outcome}")
        else:
            tally(outcome)
    report(problems, "case file")


def cli_argvs(rng, root: Path):
    """Mutated command lines of every command (none that would start a bench or stress run)."""
    case = root / "ok.toml"
    case.write_text(toml_text(seeds("none.csv")[0]))
    (root / "a_file").write_text("x")
    (root / "junk.npz").write_bytes(rng.bytes(300))
    (root / "junk.json").write_bytes(rng.bytes(100))
    records = [{}, [], {"case_file": {}, "run": {}}, {"case_file": {"base": 5}, "run": 1},
               {"case_file": {"base": ".", "files": {"bed": 5}, "content": {}}, "run": {}},
               {"case_file": {"base": ".", "files": {"bed": {"path": "nope.csv"}}}, "run": {}},
               {"case_file": {"base": ".", "content": "x"}, "run": {}},
               {"case_file": {"base": ".", "content": seeds("none.csv")[0], "name": 5},
                "run": {"n": 50, "t_end": 0.1}, "options": []},
               {"case_file": {"base": ".", "content": seeds("none.csv")[0]}, "run": [],
                "options": {}},
               {"case_file": {"base": ".", "content": seeds("none.csv")[0]},
                "run": {"n": "50", "t_end": None}, "options": {}}]
    for j, rec in enumerate(records):
        (root / f"rec_{j}.json").write_text(json.dumps(rec))
    results = []        # results files of sphsw run, each broken one way
    good = dict(x=np.linspace(0.0, 1.0, 20), Z=np.zeros(20), times=np.array([0.5, 1.0]),
                h=np.ones((2, 20)), hu=np.zeros((2, 20)))
    for j, change in enumerate([dict(x=None), dict(h=np.ones((3, 20))), dict(hu=np.ones(20)),
                                dict(times=np.zeros(0), h=np.ones((0, 20)), hu=np.ones((0, 20))),
                                dict(Z=np.array(["a"] * 20)), dict(x=np.ones((20, 1))),
                                dict(h=np.array(1.0)), dict(param_q=np.ones(2)),
                                dict(times=np.array([[0.5, 1.0]]))]):
        arrays = {k: v for k, v in {**good, **change}.items() if v is not None}
        np.savez(root / f"res_{j}.npz", **arrays)
        results.append(root / f"res_{j}.npz")
    np.save(root / "single.npy", np.ones(3))
    (root / "single.npy").rename(root / "single.npz")
    results += [root / "junk.npz", root / "nope.npz", root, root / "a_file", root / "single.npz"]
    bad_tokens = ["-1", "0", "abc", "nan", "inf", "-inf", "1e400", "", "1.5", "--", "\u00e9",
                  "1000000000", "99999999999999999999999", str(root / "a_file"),
                  str(root / "a_file" / "sub"), str(root)]
    base_run = ["run", case, "--n", "50", "--t-end", "0.1", "--out", None, "--no-progress"]
    for k in range(150):
        out = root / f"out_{k}"
        argv = [out if a is None else a for a in base_run]
        kind = rng.choice(["token", "token", "drop", "unknown", "frames", "movie", "from", "case",
                           "plot", "view", "sweep", "sweep", "report", "bench", "command"])
        if kind == "token":
            slots = [i for i, a in enumerate(argv) if i > 1 and not str(a).startswith("--")]
            argv[slots[int(rng.integers(len(slots)))]] = bad_tokens[int(rng.integers(len(bad_tokens)))]
        elif kind == "drop":
            argv = argv[:-2] if rng.random() < 0.5 else argv[:3]
            argv = argv + ["--n"] if rng.random() < 0.5 else argv
        elif kind == "unknown":
            argv.insert(int(rng.integers(1, len(argv))), rng.choice(["--colour", "-x", "--n=", "---"]))
        elif kind == "frames":
            argv += ["--frames", rng.choice(["10001", "1000000000", "0", "x", "-5"])]
        elif kind == "movie":
            argv += ["--movie"]
        elif kind == "from":
            target = rng.choice([f"rec_{j}.json" for j in range(len(records))]
                                + ["junk.json", "nope.json", "a_file", "."])
            argv = ["run", "--from", root / target, "--out", out, "--no-progress"]
        elif kind == "case":
            argv[1] = rng.choice(["no_such_case", str(root), str(root / "a_file"), "./x.toml",
                                  str(root / "junk.npz"), "", "stoker\u00e9"])
        elif kind == "plot":
            argv = ["plot", results[int(rng.integers(len(results)))]]
            if rng.random() < 0.5:
                argv += ["--times", rng.choice(["-1", "nan", "x", "1e400"])]
            argv += ["--out", out / "p.png"]
        elif kind == "view":
            argv = ["view", case, rng.choice(["--offscreen", "--frames", "--steps-per-frame",
                                              "--bench", "--n"]),
                    rng.choice(["0", "-3", "x", str(root / "a_file"), "1e9"])]
        elif kind == "sweep":
            param = rng.choice(["h_left=", "=1", "h_left=1:2:0", "h_left=uniform(1,2,1e12)",
                                "nosuch=1,2", "h_left=nan,1", "h_left=1:2:1000000000000",
                                "h_left=normal(1,-1,3)", "h_left", "h_left=1,,2",
                                "cfl=2", "h_left=true", "h_left=1:2:3", "order=3,4"])
            argv = ["sweep", case, "--param", param, "--out", out, "--no-progress"]
            extra = rng.choice(["", "--samples", "--batch", "--seed", "--workers", "--scheduler"])
            if extra:
                argv += [extra, rng.choice(["0", "-1", "x", "1000000000000", "tcp://256.0.0.1:1"])]
        elif kind == "report":
            argv = ["report", rng.choice([root, root / "nope", root / "a_file"]), "--out", out / "r.md"]
        elif kind == "bench":
            argv = ["bench", "--out", out, rng.choice(["--sizes", "--problems", "--variants", "--colour"]),
                    rng.choice(["x", "0", "-1"]) if rng.random() < 0.7 else "--quick"]
        else:
            argv = [rng.choice(["frobnicate", "", "RUN", "-v", "--verbose"])]
        yield kind, argv


def test_command_lines(tmp_path, capsys, monkeypatch):
    """Mutated ``sphsw`` command lines: exit 2, one ``sphsw: `` line, no traceback, no file."""
    rng = np.random.default_rng(SEED + 1)
    root = tmp_path / "work"
    root.mkdir()
    monkeypatch.chdir(root)
    problems = []
    for k, (kind, argv) in enumerate(cli_argvs(rng, root)):
        outcome, problem = call_cli(argv, root, capsys)
        if problem:
            problems.append(f"argv {k} ({kind}) {[str(a) for a in argv]}: {problem}")
        else:
            tally(outcome)
    report(problems, "command-line")


class Noisy:
    """An object numpy cannot make a number of."""

    def __repr__(self):
        return "Noisy()"


def api_bad(rng, n=50):
    pool = [None, True, "1.0", b"1", bytearray(b"1"), NAN, INF, -INF, -1, 0, -1e308, 1e308,
            10 ** 30, 1.5, [], [1.0], [[1.0]], {}, {"manning": "x"}, Noisy(), 1 + 1j,
            np.array(["a"]), np.array([True] * n), np.full(n, NAN), np.ones(n - 1), np.ones((n, 2)),
            lambda x: "a", lambda x: 1 / 0, lambda x: np.ones(3), lambda: 1, ("a", "b"), (0.0, NAN),
            frozenset(), range(3), np.float32(NAN), np.int64(-5), [1.0, None],
            # tables of the boundaries and sources, broken
            {1: 0.0, "a": 1.0}, {"times": [0.0, 1.0], "rates": [1.0]}, {"times": [1.0, 0.0], "rates": [0.0, 0.0]},
            {"times": np.ones((2, 2)), "rates": [0.0, 0.0]}, {"times": [0.0], "rates": lambda x, t: "a"},
            {"discharge": np.ones(3)}, {"discharge": [[NAN, 1.0]]}, {"height": [[0.0, 1.0], [0.0, 2.0]]},
            {"discharge": [[0.0, 1.0], [1.0, b"1"]]}, {"height": -1.0, "discharge": 1.0}, {"manning": -1.0},
            {"chezy": 0.0}, {"manning": 0.03, "chezy": 3.0}, {"darcy": np.full(n, INF)},
            ("wall", {"discharge": "nope.csv"}), ("periodic", "wall"), ({}, {}), ("wall",) * 3,
            {"discharge": TimeSeries("discharge", times=[1.0, 0.0], values=[1.0, 1.0])},
            {"height": TimeSeries("height", times=[0.0, 1.0], values=[NAN, 1.0])},
            {"discharge": TimeSeries("discharge", times=[0.0, 1.0], values=[1.0])},
            {"discharge": TimeSeries("discharge")},
            {"height": TimeSeries("height", func=lambda t: 1.0, sample_dt=NAN)}]
    return pool[int(rng.integers(len(pool)))]


SIM_BASE = dict(domain=(0.0, 10.0), n=50, topography=0.0, h0=1.0, hu0=0.0, bc="wall", order=1)
SCENE_KEYS = ("domain", "n", "topography", "h0", "hu0", "bc", "friction", "rain", "infiltration",
              "source", "options")


def test_simulation_and_ensemble_keywords():
    """``Simulation(...)`` and ``Ensemble(...)`` with 1-2 bad keywords: a one-line
    ``ValueError``/``TypeError`` naming one of them, before any field is acquired."""
    rng = np.random.default_rng(SEED + 2)
    keys = list(SCENE_KEYS) + list(sphsw_ti.Options.names()) + ["colour", "sweep", "shore_walls"]
    problems = []
    for k in range(150):
        kwargs = dict(SIM_BASE)
        touched = [keys[int(rng.integers(len(keys)))] for _ in range(int(rng.integers(1, 3)))]
        for key in touched:
            kwargs[key] = api_bad(rng)
        names = set(touched) | {"far field"}
        if k % 3 == 0:      # the same through an Ensemble: scene keys on a member
            member = {key: kwargs.pop(key) for key in list(kwargs)
                      if key in ("topography", "h0", "hu0", "bc", "friction", "rain", "infiltration")}
            extra = rng.choice(["", "members", "capacity", "shared_dt", "member_key"])
            ens = dict(kwargs, members=[member, {"h0": 0.5}])
            ens.pop("source", None)
            if extra == "members":
                ens["members"] = [None, {}, [], "ab", [1], {"h0"}, range(10 ** 12), [{}] * 10 ** 7,
                                  itertools.repeat({}, 10 ** 8), ({} for _ in range(3)),
                                  ][int(rng.integers(10))]
            elif extra == "capacity":
                ens["capacity"] = [0, 1, -1, 10 ** 12, "2", True, 2.5, None][int(rng.integers(8))]
            elif extra == "member_key":
                ens["members"][1]["colour"] = 1
            elif extra == "shared_dt":
                ens["shared_dt"] = ["yes", 1, None, 0.0][int(rng.integers(4))]
            if extra:
                names |= {str(extra).replace("member_key", "colour"), "member", "members"}
            outcome, problem = api_error(lambda: sphsw_ti.Ensemble(**ens), names)
        else:
            outcome, problem = api_error(lambda: sphsw_ti.Simulation(**kwargs), names)
        if problem or outcome == "accepted":
            shown = {key: (ens if k % 3 == 0 else kwargs).get(key) for key in touched}
            problems.append(f"input {k} {touched} = {str(shown)[:200]}: "
                            f"{problem or 'accepted without building'}")
        else:
            tally(outcome)
    report(problems, "API keyword")


@pytest.fixture(scope="module")
def scenes():
    """One tiny scene and a two-member ensemble for the method calls (their kernels compile
    once; every call below is refused before a step)."""
    sim = sphsw_ti.Simulation((0.0, 10.0), 50, h0=1.0, order=1)     # before no_build patches
    ens = sphsw_ti.Ensemble([{"h0": 1.0}, {"h0": 0.5}], domain=(0.0, 10.0), n=50, order=1)
    return sim, ens


BAD_TIME = [NAN, INF, -INF, -1.0, "1", b"1", True, None, [0.1], [[0.1]], 1 + 0j, Noisy(), {}]
BAD_AT = [[NAN], [-1.0], [1.0], "0", b"0", [True], [[0.0]], Noisy(), [None], 5.0, {"t": 0}]
BAD_EVERY = [0.0, -1.0, NAN, INF, "1", True, 1e-12, 5e-324, [0.1], Noisy()]
BAD_CALLBACK = [1, "f", b"f", [print], Noisy()]
BAD_STEPS = [-1, 1.5, True, "1", NAN, [1], Noisy()]
BAD_PAIR = [(1.0,), ("a", 0.0), (NAN, 0.0), (-1.0, 0.0), (1.0, INF), 5, "ab", b"ab", (True, 0.0),
            (1.0, 2.0, 3.0), {"h": 1}, Noisy(), (1.0, "0")]


def method_calls(rng, sim, ens):
    """``(call, names)``: a method of the scene or the ensemble with one or more bad arguments,
    and the names its message may give."""
    from sphsw_ti import Gauges, MassBalanceLog, Snapshots

    def pick(pool):
        return pool[int(rng.integers(len(pool)))]
    kind = rng.choice(["run", "run", "run", "far_field", "state", "topography", "setter",
                       "steady", "gauges", "snapshots", "ens_run", "ens_run", "scalars"])
    if kind in ("run", "ens_run"):
        # a scene's run to 1e-3 takes no step (max_steps=0); an ensemble's runs to its time 0
        kwargs = dict(t_end=0.0, callback=lambda s: None, at=[0.0], every=None)
        if kind == "run":
            kwargs.update(t_end=1e-3, max_steps=0)
        slots = [s for s in ("t_end", "callback", "at", "every", "max_steps") if s in kwargs]
        touched = {slots[int(rng.integers(len(slots)))] for _ in range(int(rng.integers(1, 3)))}
        pools = {"t_end": BAD_TIME, "callback": BAD_CALLBACK, "at": BAD_AT,
                 "every": BAD_EVERY if kind == "run" else [e for e in BAD_EVERY if e not in (1e-12, 5e-324)],
                 "max_steps": BAD_STEPS}
        for s in touched:
            kwargs[s] = pick(pools[s])
        if kind == "ens_run":
            if rng.random() < 0.3:
                kwargs["errors"] = pick(["ignore", None, 1, "RAISE", np.array(["raise", "mark"])])
                touched = touched | {"errors"}
            if rng.random() < 0.2:
                kwargs["t_end"] = pick([[0.0, 0.0, 0.0], [[0.0, 0.0]], [NAN, 0.0]])
                touched = touched | {"t_end"}
            target = ens
        else:
            target = sim
        names = touched | ({"callbacks"} if "callback" in touched else set())
        return (lambda: target.run(**kwargs)), names
    if kind == "far_field":
        side = pick(["left", "right"])
        return (lambda: sim.set_far_field(**{side: pick(BAD_PAIR)})), {side}
    if kind == "state":
        which = pick(["h", "hu"])
        args = {"h": np.ones(50), "hu": np.zeros(50), which: pick(
            [None, np.ones(49), "1", b"1", np.full(50, NAN), Noisy(), [True] * 50,
             np.full(50, 1e308), lambda x: 1 / 0] + ([-np.ones(50)] if which == "h" else []))}
        return (lambda: sim.set_state(args["h"], args["hu"])), {which}
    if kind == "topography":
        return (lambda: sim.set_topography(pick([None, "0", np.ones(3), NAN, 1e308, [True] * 50,
                                                 Noisy(), lambda x: x[::2]]))), {"topography"}
    if kind == "setter":
        name = pick(["cfl", "max_retries"])
        value = pick([0.0, 1.5, NAN, "0.5", True, None, -1, 2 ** 40, 0.5 + 0j])
        if name == "max_retries" and value == 0.0:
            value = 1.5
        return (lambda: setattr(sim, name, value)), {name}
    if kind == "steady":
        name = pick(["tol", "interval", "t_max"])
        return (lambda: sim.run_to_steady(**{name: pick([NAN, -1.0, 0.0, "1", True, None, INF])})), {name}
    if kind == "gauges":
        name = pick(["x", "every", "at"])
        args = {"x": [1.0], name: pick([[NAN], [-5.0], [1e9], "1", [True], [b"1"], [[1.0]], None, Noisy()]
                                       if name == "x" else BAD_EVERY if name == "every" else BAD_AT)}
        if name == "x" and args["x"] is None:
            args["x"] = []
        def run():
            sim.run(1e-3, max_steps=0, callbacks=[Gauges(sim, args.pop("x"), **args)])
        return run, {"x", "gauges", name, "callbacks"}
    if kind == "snapshots":
        cls = pick([Snapshots, MassBalanceLog])
        name = pick(["every", "at"])
        value = pick(BAD_EVERY if name == "every" else BAD_AT)
        return (lambda: sim.run(1e-3, max_steps=0, callbacks=[cls(**{name: value})])), {name, "callbacks"}
    bad = [pick(["bogus", "", "h", "T", 1, None, b"t"]) for _ in range(int(rng.integers(1, 3)))]
    return (lambda: ens.scalars(*(["t"] + bad if rng.random() < 0.5 else bad))), {"scalars"}


def test_methods(scenes):
    """Bad arguments of ``run``, ``set_far_field``, ``set_state``, ``set_topography``, the
    setters, ``run_to_steady``, the callbacks and ``Ensemble.scalars``/``run``: refused with
    a one-line message naming the argument, no step taken."""
    sim, ens = scenes
    rng = np.random.default_rng(SEED + 3)
    problems = []
    for k in range(120):
        call, names = method_calls(rng, sim, ens)
        steps = (sim.steps, list(ens.scalars("steps")["steps"]))
        outcome, problem = api_error(call, names)
        if problem or outcome != "refused":
            problems.append(f"call {k} {sorted(names)}: {problem or outcome}")
        elif (sim.steps, list(ens.scalars("steps")["steps"])) != steps or sim.t != 0.0:
            problems.append(f"call {k} {sorted(names)}: steps were taken")
        else:
            tally(outcome)
    report(problems, "method")


# What the fuzz found, one input each (the message it now gives; before: a traceback, a
# multi-line or foreign message, a file left behind, or a bad input accepted)
API_FOUND = [
    (dict(cfl=np.ones((50, 2))), "cfl must be a finite number, got an array of shape (50, 2) (float64)"),
    (dict(order=np.full(50, NAN)), "order must be 1 (the poster's scheme) or 2 (MUSCL along pairs), "
                                   "got an array of shape (50,) (float64)"),
    (dict(bore_limiter=np.ones(50)), "bore_limiter must be one of ['mc', 'minmod', 'van_albada'] or "
                                     "your own object, got an array of shape (50,)"),
    (dict(source=np.full(50, NAN)), "source must be a ti.func (i, h, u, H) -> (dh/dt, dhu/dt), got "
                                    "an array of shape (50,)"),
    (dict(specialize=("wall", {"discharge": 1.0})),       # was "unhashable type: 'dict'"
     "specialize must name only ['flat', 'wet', 'fixed_dt'], got ('wall', {'discharge': 1.0})"),
    (dict(rain={1: 0.0, "a": 1.0}),          # was "'<' not supported between 'str' and 'int'"
     "rain as a table must be {'times': [...], 'rates': [...]}, got keys [1, 'a']"),
]
ENSEMBLE_FOUND = [
    (dict(members=range(10 ** 12)), "members must be at most 4000000 at n=50 (members times "
                                    "particles <= 2e8), got 1000000000000"),
    (dict(members=itertools.repeat({}, 10 ** 8)), "members must be at most 4000000 at n=50 "
                                                  "(members times particles <= 2e8), got more than"),
    (dict(shared_dt=np.array([True, False])), "shared_dt must be True or False, got array([ True, False])"),
    (dict(infiltration=np.ones(50)), "member 0: infiltration must be a finite number >= 0 (a rate, "
                                     "m/s), got an array of shape (50,)"),
    (dict(members=[{1: 0.0, "a": 1.0}]), "member 0: unknown key 1; allowed: "),    # was a TypeError
]


@pytest.mark.parametrize("override, message", API_FOUND)
def test_found_simulation_inputs(override, message):
    with pytest.raises(ValueError, match="^" + re.escape(message)):
        sphsw_ti.Simulation(**{**SIM_BASE, **override})


@pytest.mark.parametrize("override, message", ENSEMBLE_FOUND)
def test_found_ensemble_inputs(override, message):
    members = override.pop("members", None)
    member = {k: override.pop(k) for k in list(override) if k == "infiltration"}
    with pytest.raises(ValueError, match="^" + re.escape(message)):
        sphsw_ti.Ensemble([member, {}] if members is None else members, domain=(0.0, 10.0), n=50,
                          order=1, **override)


TIMESERIES_FOUND = [     # each was taken as given, unchecked (a NaN or decreasing table ran)
    (TimeSeries("discharge", times=[1.0, 0.0], values=[1.0, 1.0]),
     "bc (left) discharge: table times must be strictly increasing, got t=1 then t=0"),
    (TimeSeries("height", times=[0.0, 1.0], values=[NAN, 1.0]),
     "bc (left) height table: height is not finite (NaN or Inf) at t=0"),
    (TimeSeries("discharge", times=[0.0, 1.0], values=[1.0]),
     "bc (left) discharge: a TimeSeries needs func, or times and values of one length, got "
     "shapes (2,) and (1,)"),
    (TimeSeries("height", func=lambda t: 1.0, sample_dt=-1.0),
     "bc (left) height sample_dt must be > 0.0, got -1.0"),
]


@pytest.mark.parametrize("series, message", TIMESERIES_FOUND)
def test_found_timeseries(series, message):
    with pytest.raises(ValueError, match="^" + re.escape(message)):
        sphsw_ti.Simulation(**{**SIM_BASE, "bc": ({series.key: series}, "wall")})
    with pytest.raises(ValueError, match=re.escape("TimeSeries times must be numbers, got an "
                                                   "element '0'")):
        TimeSeries("discharge", times=["0", "1"], values=[1.0, 1.0])     # was read as 0, 1


def test_found_method_inputs(scenes):
    sim, ens = scenes
    with pytest.raises(ValueError, match=re.escape("far field (left) must be a pair (h, hu), got b'ab'")):
        sim.set_far_field(left=b"ab")       # was taken as (97, 98)
    with pytest.raises(ValueError, match=re.escape("every=5e-324 gives inf callbacks up to t_end")):
        sim.run(1e-3, callback=lambda s: None, every=5e-324, max_steps=0)     # was OverflowError
    with pytest.raises(ValueError, match=re.escape("errors must be 'raise' or 'mark', got "
                                                   "array(['raise', 'mark'], dtype='<U5')")):
        ens.run(0.0, errors=np.array(["raise", "mark"]))      # was numpy's "truth value" error
    assert sim.far_field["left"] == (1.0, 0.0) and sim.steps == 0


def test_found_files(tmp_path, capsys, monkeypatch):
    """A results JSON of the wrong shape for --from, a bench refused after making its folder, a
    boundary table with an unclosed quote (csv.Error, not a ValueError)."""
    monkeypatch.chdir(tmp_path)
    for j, rec in enumerate([{"case_file": {"base": 5}, "run": 1},
                             {"case_file": {"base": ".", "content": seeds("x.csv")[0]},
                              "run": {"n": 50, "t_end": 0.1}, "options": []},
                             {"case_file": {"base": ".", "content": seeds("x.csv")[0]},
                              "run": {"n": "50", "t_end": 0.1}, "options": {}}]):
        (tmp_path / f"rec_{j}.json").write_text(json.dumps(rec))
        assert cli.main(["run", "--from", f"rec_{j}.json", "--out", "out"]) == 2
        why = ["case_file.base must be a folder path", "options must be a table of solver options",
               "run.n must be an integer, got '50'"][j]
        assert capsys.readouterr().err == (f"sphsw: --from rec_{j}.json: "
                                           + ("" if j == 2 else "not a results JSON of sphsw run (")
                                           + why + ("" if j == 2 else ")") + "\n")
    assert cli.main(["bench", "--out", "bench", "--problems", "x"]) == 2
    assert not (tmp_path / "bench").exists()
    (tmp_path / "q.csv").write_text('t,q\n"' + "0" * 200_000 + "\n1,1\n")
    case = tmp_path / "flood.toml"
    case.write_text(toml_text(seeds("x.csv", "q.csv")[4]))
    with pytest.raises(cases.CaseError, match=re.escape("bc (left): discharge table ")
                       + ".*q.csv: not CSV text near line 2 \\(field larger than field limit"):
        cases.load(case)
    # a domain the problem made from its parameters is named as such (was: "domain must be
    # finite [a, b] with b > a, got [0.0, -1.5]" of a case that gives no domain)
    case.write_text(toml_text({"description": "x", "problem": "thacker", "n": 50,
                               "parameters": {"L": -1.5}}))
    with pytest.raises(cases.CaseError, match=re.escape(
            "domain must be finite [a, b] with b > a, got [0.0, -1.5] (the domain of problem "
            "'thacker' from its [parameters]; give domain = [a, b] or change them)")):
        cases.load(case)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["flood.toml", "q.csv", "rec_0.json",
                                                           "rec_1.json", "rec_2.json"]
    capsys.readouterr()


def test_peak_memory_over_the_fuzz():
    """Over every input above the process's peak RSS grows by less than 1 GB (the million-row
    beds are read in chunks; huge counts are refused before anything of their size exists)."""
    if COUNTS.get("refused", 0) + COUNTS.get("valid", 0) < 300:
        pytest.skip("run with the whole fuzz (it measures the peak over every input)")
    growth = (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - START_RSS[0]) * 1024
    print(f"fuzz: {COUNTS}, peak RSS growth {growth / 1e6:.0f} MB")
    assert growth < 1e9, f"peak RSS grew by {growth / 1e6:.0f} MB over the fuzz"
