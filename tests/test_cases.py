"""Case files: bundled as package data, problems owning their domain/bc/times, external
problems, the name-or-path rule, and inputs checked on load with one-line messages."""
import math
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from sphsw_ti import cases, exact, problems
from sphsw_ti.discretization import kernels, lattice
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BASE = 'description = "x"\nproblem = "dam_break"\nn = 50\nt_end = 1\n'


def write(tmp_path, text, name="case.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


# ---------------------------------------------------------------- package data
@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """A non-editable install of this checkout (no dependencies) into a fresh folder."""
    target = tmp_path_factory.mktemp("site")
    build = tmp_path_factory.mktemp("build")
    proc = subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps",
                           "--target", str(target), ROOT],
                          capture_output=True, text=True, timeout=300, cwd=build)
    if proc.returncode != 0:
        pytest.skip(f"cannot build the package here: {proc.stderr.strip().splitlines()[-1:]}")
    return target


def in_installed(installed, cwd, *args):
    env = {**os.environ, "PYTHONPATH": str(installed)}
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, cwd=cwd,
                          env=env, timeout=300)


@pytest.mark.heavy
@pytest.mark.subprocess
def test_installed_copy_finds_bundled_cases_through_importlib_resources(installed, tmp_path):
    (tmp_path / "stoker").mkdir()        # a local folder must not shadow the bundled case
    probe = textwrap.dedent("""
        import importlib.resources, sphsw_ti
        from sphsw_ti import cases
        root = importlib.resources.files("sphsw_ti.case_files")
        assert str(cases.bundled_root()) == str(root), (cases.bundled_root(), root)
        print(sphsw_ti.__file__)
        print(str(cases.find("stoker")))
        print(" ".join(cases.load(p).name for p in cases.bundled()))
    """)
    proc = in_installed(installed, tmp_path, "-c", probe)
    assert proc.returncode == 0, proc.stderr
    module, stoker, names = proc.stdout.strip().splitlines()
    assert module.startswith(str(installed))
    assert stoker.startswith(str(installed)) and stoker.endswith("case_files/stoker.toml")
    assert set(names.split()) == {p.name[:-5] for p in cases.bundled()} and len(names.split()) == 15
    proc = in_installed(installed, tmp_path, "-m", "sphsw_ti.cli", "list")
    assert proc.returncode == 0 and "thacker" in proc.stdout and "(invalid" not in proc.stdout
    proc = in_installed(installed, tmp_path, "-m", "sphsw_ti.cli", "run", "stoker", "--n", "60",
                        "--t-end", "0.5", "--out", str(tmp_path / "x"))
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "x" / "stoker.npz").is_file()


def test_bundled_root_is_the_checkout_folder_without_an_install():
    root = cases.bundled_root()
    assert {p.name for p in cases.bundled()} == {p for p in os.listdir(root) if p.endswith(".toml")}


# ---------------------------------------------------------------- name or path
def test_a_bare_name_is_the_bundled_case_even_with_a_local_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "stoker").mkdir()
    (tmp_path / "thacker").write_text("not toml")
    for name in ("stoker", "thacker"):
        assert cases.load(cases.find(name)).description == cases.load(
            cases.bundled_root() / f"{name}.toml").description
    assert str(cases.find("./stoker")) == "stoker" or cases.find("./stoker").name == "stoker"
    with pytest.raises(cases.CaseError, match="folder"):
        cases.load(cases.find("./stoker"))
    write(tmp_path, BASE, "mine.toml")
    assert cases.load(cases.find("mine.toml")).name == "mine"
    with pytest.raises(cases.CaseError, match=r"no bundled case 'mine'.*\.toml"):
        cases.find("mine")
    with pytest.raises(cases.CaseError, match=r"write \./stoker2"):
        (tmp_path / "stoker2").mkdir()
        cases.find("stoker2")


# ---------------------------------------------------------------- problems own their numbers
@pytest.mark.parametrize("path", cases.bundled(), ids=lambda p: p.name)
def test_cases_take_domain_bc_and_times_from_the_problem(path):
    case = cases.load(path)
    setup = case.setup()
    text = path.read_text()
    if "domain" not in text:
        assert case.domain == tuple(setup.domain)
    if "bc" not in text:
        assert case.bc == setup.bc
    if case.problem == "bump_flow":          # the inflow discharge is the problem's q, once
        assert case.bc[0] == {"discharge": case.parameters["q"]}
        assert case.bc[1] == {"height": case.parameters["h_out"]}
        assert "discharge" not in text
    if case.problem == "thacker":
        p = case.parameters
        period = exact.thacker_period(p["a"], p["h0"], case.options.g)
        assert case.t_end == period and "t_end" not in text
        assert case.output_times == [period * k / 4 for k in range(1, 5)]


@pytest.mark.parametrize("q, h_out", [(4.42, 2.0), (1.0, 0.7), (0.18, 0.33)])
def test_bump_bc_follows_q_and_a_case_may_override(tmp_path, q, h_out):
    base = f'description = "x"\nproblem = "bump_flow"\nn = 50\nt_end = 1\n[parameters]\nq = {q}\nh_out = {h_out}\n'
    assert cases.load(write(tmp_path, base)).bc == [{"discharge": q}, {"height": h_out}]
    over = base.replace("t_end = 1\n", 't_end = 1\ndomain = [0.0, 30.0]\nbc = ["wall", "transmissive"]\n')
    case = cases.load(write(tmp_path, over))
    assert case.bc == ["wall", "transmissive"] and case.domain == (0.0, 30.0)


def test_thacker_period_follows_g(tmp_path):
    text = 'description = "x"\nproblem = "thacker"\nn = 50\n[solver]\ng = 2.0\n'
    case = cases.load(write(tmp_path, text))
    assert case.t_end == exact.thacker_period(1.0, 0.5, 2.0)


def test_a_problem_from_a_module_of_ones_own(tmp_path, monkeypatch):
    (tmp_path / "my_problems.py").write_text(textwrap.dedent("""
        import numpy as np
        from sphsw_ti.io.problems import Setup

        def slope(depth=0.5, tilt=0.1, g=9.81):
            return Setup(lambda x: tilt * x, lambda x: np.full_like(x, depth),
                         lambda x: np.zeros_like(x), domain=(0.0, 2.0), bc=["wall", "wall"])

        def broken(depth=1.0):
            return 42
    """))
    monkeypatch.syspath_prepend(str(tmp_path))
    text = ('description = "mine"\nproblem = "my_problems:slope"\nn = 40\nt_end = 0.1\n'
            '[parameters]\ndepth = 0.3\n')
    with pytest.raises(cases.CaseError, match="names Python code .* unless you allow it"):
        cases.load(write(tmp_path, text))          # a case file runs no code by default
    case = cases.load(write(tmp_path, text), allow_code=True)
    assert case.domain == (0.0, 2.0) and case.bc == ["wall", "wall"]
    sim = case.simulation()
    assert np.allclose(sim.state()["h"], 0.3)
    sim.run(0.05)
    assert sim.mass_drift() < 1e-12
    for problem, pattern in (("my_problems:nope", "no callable 'nope'"),
                             ("no_such_module_xyz:f", "cannot import module 'no_such_module_xyz'"),
                             ("my_problems:broken", "must return a sphsw_ti.io.problems.Setup")):
        with pytest.raises(cases.CaseError, match=pattern):
            cases.load(write(tmp_path, text.replace("my_problems:slope", problem)
                             .replace("depth = 0.3", "")), allow_code=True)
    with pytest.raises(cases.CaseError, match="unknown parameter 'width'"):
        cases.load(write(tmp_path, text.replace("depth = 0.3", "width = 1")), allow_code=True)


# ---------------------------------------------------------------- bad numbers: one line
@pytest.mark.parametrize("value", ["1e300", "1e120", "inf", "-inf", "nan"])
@pytest.mark.parametrize("key", ["h_left", "h_right", "x_dam"])
def test_huge_or_non_finite_parameters_name_the_parameter(tmp_path, key, value):
    path = write(tmp_path, BASE + f'domain = [0, 50]\n[parameters]\n{key} = {value}\n')
    with pytest.raises(cases.CaseError, match=rf"parameter '{key}'.*must be finite with \|{key}\| <="):
        cases.load(path)


@pytest.mark.parametrize("dtype", ["f64", "f32"])
def test_parameters_up_to_the_limit_load(tmp_path, dtype):
    limit = problems.magnitude_limit(9.81, dtype)
    path = write(tmp_path, BASE + f'[solver]\ndtype = "{dtype}"\n[parameters]\nh_left = {limit!r}\n')
    assert cases.load(path).parameters["h_left"] == limit
    path = write(tmp_path, BASE + f'[solver]\ndtype = "{dtype}"\n[parameters]\nh_left = {limit * 1.01!r}\n')
    with pytest.raises(cases.CaseError, match="h_left"):
        cases.load(path)


def test_non_finite_profiles_name_the_profile(tmp_path, monkeypatch):
    (tmp_path / "bad_profiles.py").write_text(textwrap.dedent("""
        import numpy as np
        from sphsw_ti.io.problems import Setup
        def nan_depth():
            return Setup(lambda x: 0 * x, lambda x: np.where(x > 0.5, np.nan, 1.0), lambda x: 0 * x,
                         domain=(0.0, 1.0))
        def huge_flow():
            return Setup(lambda x: 0 * x, lambda x: 1 + 0 * x, lambda x: 1e200 + 0 * x,
                         domain=(0.0, 1.0))
    """))
    monkeypatch.syspath_prepend(str(tmp_path))
    for fn, pattern in (("nan_depth", "its h0 is not finite"), ("huge_flow", "its hu0 reaches 1e\\+200")):
        text = f'description = "x"\nproblem = "bad_profiles:{fn}"\nn = 20\nt_end = 1\n'
        with pytest.raises(cases.CaseError, match=pattern):
            cases.load(write(tmp_path, text), allow_code=True)


@pytest.mark.parametrize("a, b", [(0, 1e-300), (0, 1e300), (-1e308, 1e308), (0, 1e-160), (0, 1e160),
                                  (0, 5e-324)])
def test_bad_domains_name_domain(tmp_path, a, b):
    path = write(tmp_path, BASE + f"domain = [{a!r}, {b!r}]\n")
    with pytest.raises(cases.CaseError, match="domain"):
        cases.load(path)


@pytest.mark.parametrize("exponent", range(-150, 151, 15))
def test_every_domain_either_loads_or_names_domain(tmp_path, exponent):
    """Property: over widths 1e-150 .. 1e150 a case either loads and builds its lattice
    coefficients, or fails with a CaseError naming the domain (never ZeroDivisionError)."""
    path = write(tmp_path, BASE + f"domain = [0.0, {10.0 ** exponent!r}]\n")
    try:
        case = cases.load(path)
    except cases.CaseError as exc:
        assert "domain" in str(exc)
        return
    grad = lattice.lattice_gradient("bell", 2.0, (case.domain[1] - case.domain[0]) / case.n)
    assert all(math.isfinite(c) and c > 0 for c in grad.coefficients)


def test_n_override_is_checked_against_the_domain(tmp_path):
    case = cases.load(write(tmp_path, BASE + "domain = [0.0, 1e-149]\n"))
    with pytest.raises(cases.CaseError, match="domain"):
        case.simulation(10 ** 7)


@pytest.mark.parametrize("times, pattern", [("[1.0, nan]", "output_times must be finite"),
                                            ("[0.5, 2.0]", r"output_times must lie in \[0, t_end=1\]"),
                                            ("[-1.0, 0.5]", "output_times must lie"),
                                            ("[inf]", "output_times must be finite"),
                                            ("[]", "output_times must be a non-empty list")])
def test_output_times_outside_the_run_are_errors(tmp_path, times, pattern):
    with pytest.raises(cases.CaseError, match=pattern):
        cases.load(write(tmp_path, BASE + f"output_times = {times}\n"))


@pytest.mark.parametrize("kernel", sorted(kernels.KERNELS))
def test_kappa_message_states_the_range_that_works(kernel):
    low = kernels.min_kappa(kernel)
    lattice.lattice_gradient(kernel, low, 0.1)                # the bound itself works
    below = np.nextafter(low, 0.0)
    if below > 1.0:
        with pytest.raises(ValueError, match=rf"needs kappa in \[{low!r}, 16\]"):
            lattice.lattice_gradient(kernel, below, 0.1)
    for kappa in np.linspace(low, 16.0, 40):                    # everything above works
        grad = lattice.lattice_gradient(kernel, kappa, 0.1)
        assert grad.reach >= 1 and all(c > 0 for c in grad.coefficients)


def test_bell_kappa_just_above_one_says_the_true_bound():
    with pytest.raises(ValueError) as info:
        lattice.lattice_gradient("bell", 1.0001, 0.1)
    low = kernels.min_kappa("bell")
    assert 1.0006 < low < 1.0008      # exp(-1/(1 - q^2)) underflows for 1/(1 - q^2) > ~700
    assert f"needs kappa in [{low!r}, 16]" in str(info.value) and "kappa > 1" not in str(info.value)
