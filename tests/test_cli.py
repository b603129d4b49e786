"""The sphsw command and case files, end to end."""
import json
import re
import subprocess
import sys

import numpy as np
import pytest

from sphsw_ti import cases
from sphsw_ti.cli import commands as cli
CASES = cases.bundled()


def sphsw(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "sphsw_ti.cli", *args], capture_output=True,
                          text=True, cwd=cwd, timeout=300)


def test_all_bundled_cases_load_and_cover_the_issue():
    names = {p.stem for p in CASES}
    assert {"lake_at_rest_bump", "leveque_perturbation", "stoker", "ritter", "bump_subcritical",
            "bump_transcritical", "bump_transcritical_shock", "thacker"} <= names
    for path in CASES:
        case = cases.load(path)
        assert case.description and case.t_end > 0


@pytest.mark.subprocess
def test_cli_run_round_trip(tmp_path):
    proc = sphsw("run", "cases/stoker.toml", "--n", "100", "--t-end", "2", "--out", str(tmp_path))
    assert proc.returncode == 0, proc.stderr
    assert "L1(h)" in proc.stdout
    data = np.load(tmp_path / "stoker.npz")
    assert data["h"].shape == (2, 100) and list(data["times"]) == [1.0, 2.0]
    summary = json.loads((tmp_path / "stoker.json").read_text())
    assert summary["n"] == 100 and summary["steps"] > 0 and summary["mass_drift"] <= 1e-13
    assert [e["t"] for e in summary["errors"]] == [1.0, 2.0]
    assert 0 < summary["errors"][-1]["L1"] < 0.05


@pytest.mark.subprocess
def test_cli_list():
    proc = sphsw("list")
    assert proc.returncode == 0 and "stoker" in proc.stdout and "thacker" in proc.stdout


@pytest.mark.parametrize("text, key", [
    ('description = "x"\nproblem = "dam_break"\ndomain = [0, 1]\nn = 50\nt_end = 1\ncolour = 1\n', "unknown key 'colour'; allowed: "),
    ('description = "x"\nproblem = "dam_break"\ndomain = [0, 1]\nn = 50\nt_end = 1\n[solver]\nspeed = 2\n', "unknown key 'speed' in [solver]; allowed: "),
    ('description = "x"\nproblem = "dam_break"\ndomain = [0, 1]\nn = 50\nt_end = 1\n[parameters]\nwidth = 2\n', "unknown parameter 'width' for problem 'dam_break'"),
    ('description = "x"\nproblem = "volcano"\ndomain = [0, 1]\nn = 50\nt_end = 1\n', "problem must be one of ["),
    ('description = "x"\nproblem = "dam_break"\ndomain = [0, 1]\nt_end = 1\n', "missing key 'n'"),
    ('this is not toml', "not valid TOML: "),
])
def test_invalid_case_files_fail_with_one_line(tmp_path, text, key):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(cases.CaseError, match=re.escape(key)):
        cases.load(path)
    err = tmp_path / "err"
    assert cli.main(["run", str(path), "--out", str(err)]) == 2
    assert not err.exists() or not any(err.iterdir())


@pytest.mark.subprocess
def test_cli_errors_are_one_line_exit_2(tmp_path):
    for args in (["run", str(tmp_path / "missing.toml")], ["run", "cases/stoker.toml", "--n", "-3"],
                 ["run"], ["frobnicate"], ["run", "cases/stoker.toml", "--n", "3", "--out", str(tmp_path)]):
        proc = sphsw(*args)
        assert proc.returncode == 2, (args, proc.stdout, proc.stderr)
        assert len(proc.stderr.strip().splitlines()) == 1 and "Traceback" not in proc.stderr
    assert not (tmp_path / "stoker.npz").exists()
