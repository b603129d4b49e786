"""A results JSON says what ran, and ``sphsw run --from`` reruns it to the same bits: every
option, the case file's tables and hash, the data files it read and their hashes, the backend
and the run's n and final time."""
import json

import numpy as np
import pytest

from sphsw_ti import cases
from sphsw_ti.cli import commands as cli


def _arrays(path):
    with np.load(path) as data:
        return {k: data[k] for k in data.files if k != "case_path"}


@pytest.mark.heavy
@pytest.mark.parametrize("name", cases.names())
def test_from_json_reruns_every_bundled_case_bit_for_bit(name, tmp_path):
    case = cases.load(cases.find(name))
    t_end = case.t_end / 50.0
    first, again = tmp_path / "first", tmp_path / "again"
    assert cli.main(["run", name, "--n", "64", "--t-end", repr(t_end), "--out", str(first),
                     "--no-progress"]) == 0
    recorded = json.loads((first / f"{name}.json").read_text())
    assert recorded["case_file"]["content"]["problem"] == case.problem
    assert recorded["case_file"]["sha256"] == case.digest
    assert set(recorded["options"]) >= {"flux", "order", "balance", "fraction_cap", "assembly"}
    assert recorded["backend"] == "x64" and recorded["run"]["n"] == 64
    if case.profile is not None:
        assert recorded["case_file"]["files"]["topography"]["sha256"]
    assert cli.main(["run", name, "--from", str(first / f"{name}.json"), "--out", str(again),
                     "--no-progress"]) == 0
    a, b = _arrays(first / f"{name}.npz"), _arrays(again / f"{name}.npz")
    assert a.keys() == b.keys()
    for key in a:
        assert np.array_equal(a[key], b[key]), (name, key)


def test_from_json_refuses_a_changed_data_file(tmp_path, capsys):
    folder = tmp_path / "case"
    folder.mkdir()
    (folder / "bed.csv").write_text("x,Z\n0,0\n10,0.1\n")
    (folder / "c.toml").write_text('description = "bed"\nproblem = "open_channel"\nn = 40\n'
                                   'domain = [0.0, 10.0]\nt_end = 0.1\n'
                                   '[topography]\nfile = "bed.csv"\n')
    assert cli.main(["run", str(folder / "c.toml"), "--out", str(tmp_path / "o"),
                     "--no-progress"]) == 0
    (folder / "bed.csv").write_text("x,Z\n0,0\n10,0.2\n")
    assert cli.main(["run", "--from", str(tmp_path / "o" / "c.json"), "--out",
                     str(tmp_path / "p"), "--no-progress"]) == 2
    assert "changed since the run" in capsys.readouterr().err
