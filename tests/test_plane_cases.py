"""2D case files and the sphsw command on them (issue 24): every bundled 2D case loads, runs
through the CLI with a closed mass balance, its results plot; bad keys are refused by name."""
import json
import re

import numpy as np
import pytest

from sphsw_ti import cases
from sphsw_ti.cli import commands as cli
from sphsw_ti.io import plane_cases, plane_problems
from sphsw_ti.io.plane_profiles import bilinear

PLANE = cases.bundled(2)
BASE = ('description = "x"\nproblem = "circular_dam_break"\ndomain = [[-1.0, 1.0], [-1.0, 1.0]]\n'
        'n = [12, 12]\nt_end = 0.05\n')


def write(tmp_path, text, name="c.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_every_bundled_2d_case_loads_with_its_problems_numbers():
    assert {p.stem for p in PLANE} == set(plane_problems.PROBLEMS)
    for path in PLANE:
        case = cases.load(path)
        setup = case.setup()
        assert case.dimension == 2 and case.description and case.t_end > 0
        assert case.domain == plane_cases._pairs(setup.domain) and case.n == setup.n
        assert case.exact_status(setup)[0] == (setup.exact is not None)


def test_case_names_are_unique_over_both_folders():
    names = cases.names(None)
    assert len(names) == len(set(names)) and set(cases.names(2)) <= set(names)
    assert cases.find("leveque_2d").parent.name == "plane"


def run(tmp_path, name, *extra):
    out = tmp_path / "out"
    assert cli.main(["run", str(name), "--out", str(out), "--no-progress", *extra]) == 0
    return out


def test_a_case_with_friction_rain_and_infiltration_books_them(tmp_path, capsys):
    """The 1D source forms in a 2D case file reach ``Simulation2D``: the mass balance closes
    with the rain and infiltration booked (the run's JSON)."""
    text = BASE + ('rain = {times = [0.0, 0.02], rates = [0.5, 0.0]}\ninfiltration = 0.01\n'
                   '[friction]\nmanning = 0.03\n')
    out = run(tmp_path, write(tmp_path, text))
    balance = json.loads((out / "c.json").read_text())["mass_balance"]
    assert balance["rain"] == pytest.approx(0.5 * 0.02 * 4.0, rel=1e-12)       # area 4
    assert 0 < balance["infiltration"] <= 0.01 * 0.05 * 4.0
    assert balance["relative"] <= 1e-13


def test_a_case_with_a_hydrograph_through_a_gap_books_it(tmp_path):
    """``bc = {left = {discharge = "hydro.csv", segment = [a, b]}}``: the hydrograph enters
    through the gap's particles only (a wall elsewhere), its volume booked (the table's
    integral times the gap's width, within 2 % at order 2), the segment in the run's record."""
    (tmp_path / "hydro.csv").write_text("t,discharge\n0,0\n0.025,0.4\n0.05,0.1\n")
    text = BASE + 'bc = {left = {discharge = "hydro.csv", segment = [-0.5, 0.5]}}\n'
    out = run(tmp_path, write(tmp_path, text))
    record = json.loads((out / "c.json").read_text())
    assert record["bc"]["left"] == {"discharge": "series", "segment": [-0.5, 0.5]}
    width = 6 * 2.0 / 12                 # the particles at y = -5/12 .. 5/12
    volume = 0.5 * 0.025 * 0.4 + 0.5 * 0.025 * (0.4 + 0.1)
    assert record["mass_balance"]["inflow_left"] == pytest.approx(volume * width, rel=2e-2)
    assert record["mass_balance"]["relative"] <= 1e-13


def test_a_case_with_a_discharge_table_along_a_side_books_it(tmp_path):
    """``bc = {left = {discharge = q, discharge_along = [[s, factor], ...]}}``: the discharge
    varies along the side as the table says (no code in the case file): the booked inflow is
    the plain side's times the mean of the factors at the side's particles (within 1 %; the
    dam break reaching the side makes both 4 % more than ``q t`` width), and the mass balance
    closes."""
    plain = json.loads((run(tmp_path / "a", write(tmp_path, BASE + 'bc = {left = {discharge = 0.2}}\n'))
                        / "c.json").read_text())
    text = BASE + ('bc = {left = {discharge = 0.2, discharge_along = [[-1.0, 0.5], [0.0, 0.5], '
                   '[1.0, 2.0]]}}\n')
    record = json.loads((run(tmp_path / "b", write(tmp_path, text)) / "c.json").read_text())
    y = -1.0 + (np.arange(12) + 0.5) * 2.0 / 12
    factor = float(np.interp(y, [-1.0, 0.0, 1.0], [0.5, 0.5, 2.0]).mean())
    assert record["mass_balance"]["inflow_left"] == pytest.approx(
        factor * plain["mass_balance"]["inflow_left"], rel=1e-2)
    assert record["mass_balance"]["relative"] <= 1e-13


@pytest.mark.parametrize("name, extra", [
    ("partial_dam_break", ["--n", "24", "--t-end", "0.5"]),          # open side, an emerged dam
    ("leveque_2d", ["--n", "20,10", "--t-end", "0.02"]),             # transmissive all round
    ("tide_bay", ["--n", "20", "--t-end", "300"]),                   # a height in time
])
def test_bundled_cases_run_through_the_cli_with_a_closed_mass_balance(tmp_path, capsys, name, extra):
    out = run(tmp_path, name, *extra)
    line = capsys.readouterr().out.splitlines()[0]
    assert re.search(r"mass balance residual=\S+ net boundary inflow=", line), line
    data = np.load(out / f"{name}.npz")
    summary = json.loads((out / f"{name}.json").read_text())
    assert int(data["dimension"]) == 2 and data["h"].ndim == 3
    assert np.all(np.isfinite(data["h"])) and data["h"].min() >= 0 and data["h"].max() > 0
    assert summary["mass_balance"]["relative"] <= 1e-13
    assert np.all(np.abs(data["mass_residual"]) <= 1e-12 * data["mass"].max())
    assert summary["case_file"]["content"]["problem"] == name
    if name == "partial_dam_break":
        assert data["h"].shape[1:] == (24, 24)
        assert summary["open_sides"] == ["right"]


def test_run_npz_plot_round_trip_with_frames_and_gauges(tmp_path, capsys):
    path = write(tmp_path, BASE + 'output_times = [0.025, 0.05]\n[gauges]\npoints = [[0.0, 0.0], [0.9, -0.9]]\n'
                 'every_steps = 2\n')
    out = run(tmp_path, path, "--frames", "2")
    assert sorted(p.name for p in out.iterdir()) == ["c.json", "c.npz", "c_0000.png", "c_0001.png",
                                                     "c_gauges.csv"]
    data = np.load(out / "c.npz")
    assert list(data["times"]) == [0.025, 0.05] and data["hv"].shape == (2, 12, 12)
    assert data["gauge_h"].shape[1] == 2 and data["gauge_h"][0, 0] == 1.0     # inside r < 0.55
    header = (out / "c_gauges.csv").read_text().splitlines()[0]
    assert header == "gauge,x,y,t,h,hu,hv,H"
    capsys.readouterr()
    assert cli.main(["plot", str(out / "c.npz")]) == 0
    assert "wrote 2 images" in capsys.readouterr().out
    assert (out / "c_t0.png").stat().st_size > 1000 and (out / "c_t1.png").is_file()
    assert cli.main(["plot", str(out / "c.npz"), "--times", "0.05", "--out", str(tmp_path / "one.png")]) == 0
    assert (tmp_path / "one.png").is_file()
    again = tmp_path / "again"        # --from reruns what the JSON records: the same bits
    assert cli.main(["run", "--from", str(out / "c.json"), "--out", str(again), "--no-progress"]) == 0
    rerun = np.load(again / "c.npz")
    assert all(np.array_equal(data[k], rerun[k]) for k in data.files if k != "case_path")


@pytest.mark.parametrize("text, key", [
    (BASE + "colour = 1\n", "unknown key 'colour'; allowed in a 2D case"),
    ('description = "x"\nproblem = "dam_break"\nn = [10, 10]\n',
     "problem 'dam_break' is a 1D problem, but its n read as a 2D case's"),
    (BASE + "[particles]\npositions = [0.1]\n", "[particles] positions must be an (N, 2) array"),
    (BASE + "[particles]\npositions = [[0.1, 2.0]]\n", "[particles] positions must lie strictly inside"),
    (BASE + "[particles]\nresolution = [[0.0, 1.0]]\n", "[particles] resolution is the 1D table"),
    (BASE + "[particles]\njitter = 0.5\n", "[particles] jitter must lie in [0, 0.5)"),
    (BASE + "[particles]\njitter = 0.2\nfile = \"p.csv\"\n", "[particles] needs exactly one of"),
    (BASE + "[particles]\nfile = \"missing.csv\"\n", "[particles] file "),
    (BASE + "[particles]\npositions = [[0.1, 0.2]]\nseed = 3\n", "seed goes with jitter only"),
    (BASE + "infiltration = -1e-5\n", "infiltration must be a finite number >= 0"),
    (BASE + "friction = {mannings = 0.02}\n", "friction law must be one of"),
    (BASE + "friction = {manning = -0.02}\n", "friction manning coefficient n must be >= 0"),
    (BASE + "rain = {times = [0.0, 1.0], rates = [0.1]}\n", "rain rates must be a list as long as times"),
    (BASE + "[gauges]\nx = [0.1]\n", "[gauges] x is the 1D form"),
    (BASE + "[gauges]\npoints = [[3.0, 0.0]]\n", "[gauges] point (3, 0) is outside the domain"),
    (BASE + "[solver]\nbalance = \"moving\"\n", "[solver] balance = 'moving' is not built in the plane"),
    (BASE + "[solver]\nspeed = 1\n", "unknown key 'speed' in [solver]"),
    (BASE + "[solver]\ndiagonal = 2.0\n", "[solver] diagonal must lie in [0, 0.9]"),
    (BASE + "[parameters]\nradius = -1.0\n", "parameter 'radius' must be > 0"),
    (BASE + "[parameters]\nwidth2 = 1.0\n", "unknown parameter 'width2' for problem 'circular_dam_break'"),
    (BASE + 'bc = {left = "wall", front = "wall"}\n', "bc: unknown side 'front'"),
    (BASE + 'bc = {left = "periodic"}\n', "left and right must both be periodic"),
    (BASE + "bc = {discharge = 1e300}\n", "bc left discharge = 1e+300 must lie within"),
    (BASE + 'bc = {left = {discharge = 0.1, discharge_along = [[0.5, 1.0], [0.1, 2.0]]}}\n',
     "bc (left) discharge_along must hold finite numbers with s increasing"),
    (BASE.replace("n = [12, 12]", "n = [12, 0]"), "n must be [nx, ny] with positive integers"),
    (BASE.replace("n = [12, 12]", "n = [12, 12, 3]"), "n must be [nx, ny] in a 2D case"),
    (BASE.replace("[[-1.0, 1.0], [-1.0, 1.0]]", "[[1.0, -1.0], [-1.0, 1.0]]"), "domain along x must be"),
    (BASE.replace('problem = "circular_dam_break"\n', 'problem = "thacker_paraboloid"\n')
     .replace("domain = [[-1.0, 1.0], [-1.0, 1.0]]\n", "") + "[parameters]\nr0 = 2.0\n", "parameter 'r0' must be < a=1.0"),
    (BASE + "[topography]\nfile = \"missing.npz\"\n", "[topography] "),
])
def test_bad_2d_case_files_are_refused_by_name(tmp_path, text, key):
    with pytest.raises(cases.CaseError, match=re.escape(key)):
        cases.load(write(tmp_path, text))


def test_a_1d_domain_with_a_plane_problem_is_refused(tmp_path):
    text = BASE.replace("domain = [[-1.0, 1.0], [-1.0, 1.0]]", "domain = [0.0, 1.0]")
    with pytest.raises(cases.CaseError, match=re.escape("domain must be [[x0, x1], [y0, y1]]")):
        cases.load(write(tmp_path, text))


@pytest.mark.heavy
def test_view_of_a_2d_case_writes_its_frames_offscreen(tmp_path, capsys):
    """``sphsw view`` of a 2D case is the 3D view (``PlaneViewer``; matplotlib without
    Vulkan): K whole frames offscreen, and the bench line."""
    out = tmp_path / "frames"
    assert cli.main(["view", "thacker_paraboloid", "--n", "24", "--offscreen", str(out),
                     "--frames", "3", "--steps-per-frame", "2"]) == 0
    frames = sorted(out.glob("*.png"))
    assert len(frames) == 3 and all(f.stat().st_size > 1000 for f in frames)
    assert "wrote 3 frames" in capsys.readouterr().out
    assert cli.main(["view", "thacker_paraboloid", "--n", "24", "--bench", "2"]) == 0
    assert "n=24x24" in capsys.readouterr().out


def test_n_pair_is_refused_for_a_1d_case(capsys, tmp_path):
    assert cli.main(["run", "stoker", "--n", "10,10", "--out", str(tmp_path)]) == 2
    assert "NX,NY is for 2D cases" in capsys.readouterr().err


def test_n_keeps_the_case_aspect():
    case = cases.load(cases.find("leveque_2d"))
    assert case.lattice_n(30) == (30, 15) and case.lattice_n((7, 9)) == (7, 9)


def test_bilinear_is_exact_on_bilinear_functions_and_a_bed_file_is_sampled(tmp_path):
    rng = np.random.default_rng(3)
    xs, ys = np.sort(rng.uniform(-1, 3, 9)), np.sort(rng.uniform(0, 2, 7))
    f = lambda x, y: 0.3 + 2.0 * x - 1.5 * y + 0.7 * x * y      # bilinear: reproduced exactly
    X, Y = rng.uniform(xs[0], xs[-1], 50), rng.uniform(ys[0], ys[-1], 50)
    assert np.allclose(bilinear(xs, ys, f(*np.meshgrid(xs, ys, indexing="ij")), X, Y), f(X, Y),
                       rtol=0, atol=1e-13)
    gx, gy = np.linspace(-1.0, 1.0, 5), np.linspace(-1.0, 1.0, 4)
    GX, GY = np.meshgrid(gx, gy, indexing="ij")
    np.savez(tmp_path / "bed.npz", x=gx, y=gy, Z=0.1 * GX + 0.2 * GY, H=np.full(GX.shape, 0.5))
    case = cases.load(write(tmp_path, BASE + '[topography]\nfile = "bed.npz"\n'))
    assert case.files["topography"]["sha256"] and not case.exact_status()[0]
    from sphsw_ti.plane.lattice import PlaneLattice
    PX, PY = PlaneLattice.build(case.domain, case.n, "bell", 2.0, 2).grid()
    scene = case.scene()
    assert np.allclose(scene["topography"](PX, PY), 0.1 * PX + 0.2 * PY, atol=1e-14)
    assert np.allclose(scene["h0"](PX, PY), 0.5 - 0.1 * PX - 0.2 * PY, atol=1e-14)
    np.savez(tmp_path / "small.npz", x=gx, y=np.linspace(0.0, 1.0, 4), Z=GX)
    with pytest.raises(cases.CaseError, match=r"covers y in \[0, 1\]"):
        cases.load(write(tmp_path, BASE + '[topography]\nfile = "small.npz"\n'))
    np.savez(tmp_path / "lattice.npz", Z=np.zeros((12, 12)))
    case = cases.load(write(tmp_path, BASE + '[topography]\nfile = "lattice.npz"\n'))
    with pytest.raises(cases.CaseError, match=r"fits one n only"):
        case.simulation((10, 10))


def test_thacker_case_against_its_exact_solution(tmp_path):
    out = run(tmp_path, "thacker_paraboloid", "--n", "40")
    summary = json.loads((out / "thacker_paraboloid.json").read_text())
    assert summary["exact"]["applies"] and len(summary["errors"]) == 4
    assert 0 < summary["errors"][-1]["L1"] < 1e-3, summary["errors"]     # 4.8e-4 measured


@pytest.mark.heavy
def test_thacker_case_error_falls_from_n_to_2n(tmp_path):
    l1 = []
    for n in (40, 80):
        out = run(tmp_path / str(n), "thacker_paraboloid", "--n", str(n))
        l1.append(json.loads((out / "thacker_paraboloid.json").read_text())["errors"][-1]["L1"])
    assert l1[1] < 0.6 * l1[0], l1


@pytest.mark.heavy
def test_random_2d_case_files_load_run_and_close_the_mass_balance(tmp_path):
    """Random problems, parameters, sides (on gaps too) and lattices: each loads, runs a few
    steps through ``runner.run_case`` with finite ``h >= 0`` and a mass residual at round-off."""
    from sphsw_ti.io import runner
    rng = np.random.default_rng(24)
    kinds = ['"wall"', '"transmissive"', "{discharge = 0.05}", "{height = 0.4}",
             "{discharge = 0.05, height = 0.4}"]
    draws = {"circular_dam_break": lambda: {"h_in": rng.uniform(0.2, 2.0), "h_out": rng.choice([0.0, 0.05, 0.3]),
                                            "radius": rng.uniform(0.2, 0.8), "bump": rng.uniform(0, 0.5)},
             "leveque_2d": lambda: {"amplitude": rng.uniform(-0.1, 0.2), "H0": rng.uniform(0.9, 1.5)},
             "lake_at_rest_islands": lambda: {"H0": rng.uniform(0.3, 1.5), "scale": rng.uniform(0.1, 1.5)},
             "thacker_paraboloid": lambda: {"r0": rng.uniform(0.3, 0.9), "h0": rng.uniform(0.05, 0.3)},
             "partial_dam_break": lambda: {"h_down": rng.choice([0.0, 1.0, 5.0])},
             "three_mounds": lambda: {"h_dam": rng.uniform(0.5, 2.5)}}
    for k in range(8):
        problem = str(rng.choice(sorted(draws)))
        params = "\n".join(f"{key} = {float(v)!r}" for key, v in draws[problem]().items())
        if rng.random() < 0.3:
            sides = 'bc = "periodic"\n'
        else:
            (x0, x1), (y0, y1) = plane_problems.PROBLEMS[problem]().domain
            chosen = []
            for s in ("left", "right", "bottom", "top"):
                kind = str(rng.choice(kinds))
                if kind.startswith("{") and rng.random() < 0.5:       # on a gap of the side
                    lo, hi = (y0, y1) if s in ("left", "right") else (x0, x1)
                    a = lo + rng.uniform(0, 0.6) * (hi - lo)
                    kind = kind[:-1] + f", segment = [{a!r}, {a + 0.4 * (hi - lo)!r}]}}"
                chosen.append(f"{s} = {kind}")
            sides = "bc = {" + ", ".join(chosen) + "}\n"
        n = [int(rng.integers(6, 20)), int(rng.integers(6, 20))]
        text = (f'description = "random {k}"\nproblem = "{problem}"\nn = {n}\n{sides}'
                f'[solver]\norder = {int(rng.integers(1, 3))}\n[parameters]\n{params}\n')
        case = cases.load(write(tmp_path, text, f"r{k}.toml"))
        sim = case.simulation()
        t = sim.run(case.t_end, max_steps=20).t          # the time of 20 steps, then again
        sim.reset()
        res = runner.run_case(case, t_end=t, sim=sim)
        h = res["snapshots"][-1]["h"]
        assert np.all(np.isfinite(h)) and h.min() >= 0, text
        assert res["mass_balance"]["relative"] <= 1e-13, (text, res["mass_balance"])


def test_a_case_with_an_obstacle_image_keeps_it_dry_and_closes_the_mass(tmp_path):
    """``mask = "walls.png"`` next to the case: the particles under its dark pixels are solid
    (dry after the run), the mass balance closes; a missing image is refused by name."""
    from matplotlib import image
    pixels = np.ones((40, 40))
    pixels[10:30, 18:22] = 0.0                      # a wall across the middle, rows from the top
    image.imsave(tmp_path / "walls.png", pixels, cmap="gray", vmin=0, vmax=1)
    out = run(tmp_path, write(tmp_path, BASE + 'mask = "walls.png"\n'))
    data = np.load(out / "c.npz")
    x, y = data["x"], data["y"]
    solid = (np.abs(x) < 0.1) & (np.abs(y) < 0.5)   # columns 18..21 of 40, rows 10..29
    assert solid.any() and np.all(data["h"][-1][solid] == 0.0)
    assert json.loads((out / "c.json").read_text())["mass_balance"]["relative"] <= 1e-13
    with pytest.raises(cases.CaseError, match="mask "):
        cases.load(write(tmp_path, BASE + 'mask = "none.png"\n', "d.toml"))


def test_a_case_on_particles_anywhere_runs_plots_and_reruns(tmp_path, capsys):
    """``[particles]``: a jittered lattice (seeded; ``--n`` makes a new one) and a file of
    points run through the CLI on particles anywhere: ``(N,)`` results, the mass balance
    closed, the figures drawn on the particles, ``--from`` the same bits; a file's points with
    ``--n``, a jittered set over the particles' cap and a run over the work budget are refused
    by name (the last two raised IndexError and MemoryError first)."""
    pytest.importorskip("scipy")
    path = write(tmp_path, BASE + 'output_times = [0.025, 0.05]\nmask = "rock.png"\n'
                 '[particles]\njitter = 0.3\nseed = 4\n')
    from matplotlib import image
    Y, X = np.meshgrid(np.linspace(1, -1, 64), np.linspace(-1, 1, 64), indexing="ij")
    image.imsave(tmp_path / "rock.png", np.where((X - 0.6) ** 2 + Y ** 2 < 0.1, 0.0, 1.0),
                 cmap="gray", vmin=0.0, vmax=1.0)
    out = run(tmp_path, path, "--frames", "1")
    data, record = np.load(out / "c.npz"), json.loads((out / "c.json").read_text())
    assert data["x"].shape == (144,) and data["h"].shape == (2, 144)
    assert record["n"] == [144] and record["mass_balance"]["relative"] <= 1e-13
    assert (out / "c_0000.png").stat().st_size > 10_000
    case = cases.load(path)
    points = case.positions()
    assert np.array_equal(points, plane_cases.jittered_lattice(case.domain, (12, 12), 0.3, 4))
    assert case.positions(24).shape == (576, 2)
    assert cli.main(["plot", str(out / "c.npz")]) == 0
    again = tmp_path / "again"
    assert cli.main(["run", "--from", str(out / "c.json"), "--out", str(again), "--no-progress"]) == 0
    rerun = np.load(again / "c.npz")
    assert all(np.array_equal(data[k], rerun[k]) for k in data.files if k != "case_path")
    np.savetxt(tmp_path / "p.csv", points[::2], delimiter=",", header="x,y")
    file_case = write(tmp_path, BASE + '[particles]\nfile = "p.csv"\n', "f.toml")
    out = run(tmp_path / "f", file_case)
    assert np.array_equal(np.load(out / "f.npz")["x"], points[::2, 0])
    capsys.readouterr()
    assert cli.main(["run", str(file_case), "--n", "20", "--out", str(tmp_path / "g"),
                     "--no-progress"]) == 2
    assert "n (--n) cannot change them" in capsys.readouterr().err
    for extra, message in ((["--n", "300"], "jitters 90000 particles; particles anywhere take at "
                            "most 50000"), (["--t-end", "1e7"], "at n=[144] needs about")):
        assert cli.main(["run", str(path), *extra, "--out", str(tmp_path / "h"),
                         "--no-progress"]) == 2
        assert message in capsys.readouterr().err
