"""Tests of the exact shallow-water solutions in sphsw_ti.exact."""

import importlib.util
import math
import pathlib

import numpy as np
import pytest

try:
    from sphsw_ti import exact
except Exception:  # package __init__ missing or broken: load the module by path
    _path = pathlib.Path(__file__).resolve().parents[1] / "sphsw_ti" / "exact.py"
    _spec = importlib.util.spec_from_file_location("sphsw_ti_exact", _path)
    exact = importlib.util.module_from_spec(_spec)
    _spec.loader.exec_module(exact)

G = 9.81


def trapz(y, x):
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(x)))


# --------------------------------------------------------------- dam break

@pytest.mark.parametrize("hl,hr", [(2.0, 1.0), (1.0, 0.1), (10.0, 0.01), (0.005, 0.001)])
def test_stoker_middle_state_jump_conditions(hl, hr):
    hm, um, s = exact.stoker_middle_state(hl, hr, G)
    assert hr < hm < hl and um > 0 and s > um
    # Rankine-Hugoniot across the shock (right state at rest)
    mass = s * (hm - hr) - hm * um
    mom = s * hm * um - (hm * um ** 2 + 0.5 * G * (hm ** 2 - hr ** 2))
    assert abs(mass) <= 1e-10 * hm * um
    assert abs(mom) <= 1e-10 * 0.5 * G * hm ** 2
    # Riemann invariant across the rarefaction
    assert abs(um + 2 * math.sqrt(G * hm) - 2 * math.sqrt(G * hl)) <= 1e-10 * math.sqrt(G * hl)
    # the profile carries that middle state and puts the shock at x_dam + s t
    t, x0 = 0.7, 3.0
    cm = math.sqrt(G * hm)
    xmid = x0 + t * 0.5 * (um - cm + s)
    eps = 1e-9 * t * s
    xx = np.array([xmid, x0 + s * t - eps, x0 + s * t + eps, x0 + (um - cm) * t])
    h, hu = exact.dam_break(xx, t, hl, hr, x0, G)
    assert h.dtype == np.float64 and hu.dtype == np.float64
    np.testing.assert_allclose(h[:2], hm, rtol=1e-12)
    np.testing.assert_allclose(hu[:2], hm * um, rtol=1e-12)
    assert h[2] == hr and hu[2] == 0.0
    assert abs(h[3] - hm) <= 1e-10 * hm  # rarefaction tail meets the plateau


@pytest.mark.parametrize("hr", [0.0, 0.1, 1.0])
def test_dam_break_conserves_mass_and_momentum_balance(hr):
    hl, x0, t = 2.0, 0.0, 2.0
    x = np.linspace(-50.0, 50.0, 1_000_001)
    h, hu = exact.dam_break(x, t, hl, hr, x0, G)
    dx = x[1] - x[0]
    # a jump costs the trapezoid rule at most dx * |jump| / 2
    jh = jq = 0.0
    if hr > 0:
        hm, um, _ = exact.stoker_middle_state(hl, hr, G)
        jh, jq = hm - hr, hm * um
    mass0 = hl * 50.0 + hr * 50.0
    assert abs(trapz(h, x) - mass0) <= 1e-6 * mass0
    assert abs(trapz(h, x) - mass0) <= 0.5 * dx * jh + 1e-9 * mass0
    # d/dt int hu = flux difference g/2 (hl^2 - hr^2) (walls far away)
    mom = 0.5 * G * (hl ** 2 - hr ** 2) * t
    assert abs(trapz(hu, x) - mom) <= 0.5 * dx * jq + 1e-9 * mom
    assert np.all(h >= 0.0)


# --------------------------------------------------------------- dam break over a step

STEP_CASES = [(1.0, 0.3, 0.2), (2.0, 0.5, 0.4), (1.0, 0.6, -0.1)]


def test_wall_bore_satisfies_rankine_hugoniot_over_random_flows():
    """Random depths and Froude numbers: the reflected bore conserves mass and momentum across
    its jump, ``s [h] = [h u]`` and ``s [h u] = [h u^2 + g h^2 / 2]``, water at rest behind."""
    rng = np.random.default_rng(5)
    for h0, fr in zip(rng.uniform(1e-3, 10.0, 20), rng.uniform(0.01, 5.0, 20)):
        u0 = fr * math.sqrt(G * h0)
        h1, s = exact.wall_bore(h0, u0, G)
        assert h1 > h0 and s < 0.0
        assert s * (h1 - h0) == pytest.approx(-h0 * u0, rel=1e-12)
        momentum = 0.5 * G * h1 * h1 - (h0 * u0 * u0 + 0.5 * G * h0 * h0)
        assert s * (-h0 * u0) == pytest.approx(momentum, rel=1e-12)
    with pytest.raises(ValueError, match="wall_bore needs h0 > 0 and u0 > 0"):
        exact.wall_bore(1.0, 0.0)


@pytest.mark.parametrize("hl,hr,dz", STEP_CASES)
def test_step_dam_break_jump_relations(hl, hr, dz):
    """Rarefaction invariant, the energy-conserving standing wave at the step (q and Bernoulli
    continuous, subcritical), Rankine-Hugoniot at the shock; the step's force g hbar dz has
    hbar between the two depths next to the step."""
    st = exact.step_dam_break_states(hl, hr, dz, G)
    h1, u1, h2, u2, s = (st[k] for k in ("h1", "u1", "h2", "u2", "s"))
    assert abs(u1 + 2 * math.sqrt(G * h1) - 2 * math.sqrt(G * hl)) <= 1e-12 * math.sqrt(G * hl)
    assert abs(h1 * u1 - h2 * u2) <= 1e-13 * h1 * u1
    e1, e2 = 0.5 * u1 ** 2 + G * h1, 0.5 * u2 ** 2 + G * (h2 + dz)
    assert abs(e1 - e2) <= 1e-13 * e1
    assert u1 ** 2 < G * h1 and u2 ** 2 < G * h2             # subcritical on both sides
    assert abs(s * (h2 - hr) - h2 * u2) <= 1e-12 * h2 * u2     # mass across the shock
    mom = s * h2 * u2 - (h2 * u2 ** 2 + 0.5 * G * (h2 ** 2 - hr ** 2))
    assert abs(mom) <= 1e-10 * G * h2 ** 2 and s > 0.0
    force = (h1 * u1 ** 2 + 0.5 * G * h1 ** 2) - (h2 * u2 ** 2 + 0.5 * G * h2 ** 2)
    hbar = force / (G * dz)
    assert min(h1, h2) < hbar < max(h1, h2)


@pytest.mark.parametrize("hl,hr,dz", STEP_CASES)
def test_step_dam_break_profile_conserves_mass(hl, hr, dz):
    t, x0 = 1.5, 0.3
    x = np.linspace(-20.0, 20.0, 800_001)
    h, hu = exact.step_dam_break(x, t, hl, hr, dz, x0, G)
    h0, hu0 = exact.step_dam_break(x, 0.0, hl, hr, dz, x0, G)
    assert np.all(hu0 == 0.0) and np.all(h >= 0.0) and h.dtype == np.float64
    # jumps at the step and the shock cost the trapezoid rule at most dx |jump| / 2 each
    dx = x[1] - x[0]
    st = exact.step_dam_break_states(hl, hr, dz, G)
    slack = 0.5 * dx * (abs(st["h1"] - st["h2"]) + (st["h2"] - hr) + hl + hr)
    assert abs(trapz(h, x) - trapz(h0, x)) <= slack
    # the states on both sides of the step and behind the shock
    probe = np.array([x0 - 1e-9, x0, x0 + st["s"] * t - 1e-9, x0 + st["s"] * t + 1e-9])
    hp, hup = exact.step_dam_break(probe, t, hl, hr, dz, x0, G)
    np.testing.assert_allclose(hp, [st["h1"], st["h2"], st["h2"], hr], rtol=1e-14)
    np.testing.assert_allclose(hup[:3], st["h1"] * st["u1"], rtol=1e-13)
    Z = exact.step_topography(x, dz, x0)
    assert Z[x < x0].max() == 0.0 and Z[x >= x0].min() == dz


def test_step_dam_break_without_step_is_stoker():
    x = np.linspace(-10.0, 10.0, 2001)
    h, hu = exact.step_dam_break(x, 0.8, 2.0, 0.7, 0.0, 0.0, G)
    hs, hus = exact.dam_break(x, 0.8, 2.0, 0.7, 0.0, G)
    np.testing.assert_allclose(h, hs, rtol=1e-13, atol=0)
    np.testing.assert_allclose(hu, hus, rtol=1e-12, atol=1e-15)
    # a vanishing step tends to it
    st = exact.step_dam_break_states(2.0, 0.7, 1e-7, G)
    hm = exact.stoker_middle_state(2.0, 0.7, G)[0]
    assert abs(st["h1"] - hm) < 1e-6 and abs(st["h2"] - hm) < 1e-6


def test_step_dam_break_refuses_what_it_does_not_cover():
    with pytest.raises(ValueError, match="critical"):
        exact.step_dam_break_states(1.0, 0.01, 0.5, G)      # chokes at the step
    with pytest.raises(ValueError, match="h_right"):
        exact.step_dam_break_states(1.0, 0.0, 0.2, G)       # dry right side
    with pytest.raises(ValueError, match="flows to the"):
        exact.step_dam_break_states(0.4, 0.3, 0.2, G)


def test_ritter_front_and_fan():
    hl, x0, t = 1.5, 2.0, 0.4
    cl = math.sqrt(G * hl)
    front = x0 + 2 * cl * t
    xx = np.array([x0 - cl * t - 1e-9, front - 1e-3, front + 1e-9, front + 1.0, x0])
    h, hu = exact.dam_break(xx, t, hl, 0.0, x0, G)
    assert h[0] == hl and hu[0] == 0.0
    assert 0.0 < h[1] < 1e-6  # h ~ (2c_l - xi)^2/(9g) -> 0 quadratically
    assert h[2] == 0.0 and h[3] == 0.0 and hu[2] == 0.0
    np.testing.assert_allclose(h[4], 4 * hl / 9, rtol=1e-14)  # classic 4/9 h_l at the dam
    np.testing.assert_allclose(hu[4] / h[4], 2 * cl / 3, rtol=1e-14)


def test_dam_break_t0_is_step():
    x = np.linspace(0.0, 10.0, 101)
    for hl, hr in [(2.0, 1.0), (1.0, 0.0), (0.3, 1.2)]:
        h, hu = exact.dam_break(x, 0.0, hl, hr, 5.0, G)
        np.testing.assert_array_equal(h, np.where(x < 5.0, hl, hr))
        np.testing.assert_array_equal(hu, 0.0)


@pytest.mark.parametrize("hl,hr", [(2.0, 1.0), (1.0, 0.0)])
def test_dam_break_mirror(hl, hr):
    x0, t = 5.0, 0.3
    x = np.linspace(0.0, 10.0, 2001) + 1.234e-4  # avoid sampling exactly on a jump
    h, hu = exact.dam_break(x, t, hl, hr, x0, G)
    hm, hum = exact.dam_break(2 * x0 - x, t, hr, hl, x0, G)
    np.testing.assert_allclose(hm, h, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(hum, -hu, rtol=1e-13, atol=1e-15)
    assert np.any(hu > 0) and np.all(hum <= 0)


# -------------------------------------------------------------------- bump

def froude(h, q):
    return q / (h * np.sqrt(G * h))


def energy(h, q, z):
    return h + q ** 2 / (2 * G * h ** 2) + z


def test_bump_topography():
    x = np.array([0.0, 8.0, 9.0, 10.0, 11.5, 12.0, 25.0])
    np.testing.assert_allclose(exact.bump_topography(x),
                               [0, 0, 0.15, 0.2, 0.2 - 0.05 * 2.25, 0, 0], atol=1e-15)


@pytest.mark.parametrize("q,h_out,sub_outlet", [(4.42, 2.0, True), (1.53, 0.66, False),
                                                (0.18, 0.33, True)])
def test_bump_discharge_and_outlet(q, h_out, sub_outlet):
    x = np.linspace(0.0, 25.0, 1001)
    h, hu = exact.bump_steady(x, q, h_out, G)
    assert h.shape == x.shape and h.dtype == np.float64 and np.all(h > 0)
    np.testing.assert_array_equal(hu, q)
    # the outlet depth is honoured where the outflow is subcritical
    assert (abs(h[-1] - h_out) <= 1e-12) == sub_outlet


def test_bump_subcritical():
    q, h_out = 4.42, 2.0
    x = np.linspace(0.0, 25.0, 2501)
    h, _ = exact.bump_steady(x, q, h_out, G)
    z = exact.bump_topography(x)
    e = energy(h, q, z)
    assert np.max(np.abs(e - e[-1])) <= 1e-10
    assert np.all(froude(h, q) < 1.0)
    assert exact.bump_shock_position(q, h_out, G) is None
    assert h[1000] == np.min(h)  # depth is smallest on the crest


def _transcritical_checks(q, h_out, x, h, x_end):
    hc = (q * q / G) ** (1 / 3)
    z = exact.bump_topography(x)
    fr = froude(h, q)
    assert np.all(fr[x < 10.0] < 1.0)
    assert np.all(fr[(x > 10.0) & (x < x_end)] > 1.0)
    h10, _ = exact.bump_steady(np.array([10.0]), q, h_out, G)
    assert abs(froude(h10[0], q) - 1.0) <= 1e-8
    e_c = 1.5 * hc + 0.2
    smooth = x < x_end
    assert np.max(np.abs(energy(h[smooth], q, z[smooth]) - e_c)) <= 1e-10


def test_bump_transcritical_no_shock():
    q, h_out = 1.53, 0.66
    assert exact.bump_shock_position(q, h_out, G) is None
    x = np.linspace(0.0, 25.0, 2501)
    h, _ = exact.bump_steady(x, q, h_out, G)
    _transcritical_checks(q, h_out, x, h, np.inf)
    assert np.all(froude(h[x > 10.0], q) > 1.0)  # supercritical to the outlet
    assert h[-1] < h_out
    # no jump: h_out is below the conjugate depth of the supercritical outflow
    h1 = h[-1]
    h2 = 0.5 * h1 * (math.sqrt(1 + 8 * froude(h1, q) ** 2) - 1)
    assert h_out < h2


def test_bump_transcritical_shock():
    q, h_out = 0.18, 0.33
    xs = exact.bump_shock_position(q, h_out, G)
    assert xs is not None and 10.0 < xs < 12.0
    assert abs(xs - 11.6655) < 5e-3  # SWASHES reports x_shock ~ 11.665
    x = np.linspace(0.0, 25.0, 2501)
    h, _ = exact.bump_steady(x, q, h_out, G)
    _transcritical_checks(q, h_out, x, h, xs)
    z = exact.bump_topography(x)
    after = x >= xs
    e_out = h_out + q ** 2 / (2 * G * h_out ** 2)
    assert np.max(np.abs(energy(h[after], q, z[after]) - e_out)) <= 1e-10
    assert np.all(froude(h[after], q) < 1.0)
    # conjugate-depth (momentum) relation across the jump
    hj, _ = exact.bump_steady(np.array([np.nextafter(xs, -np.inf), xs]), q, h_out, G)
    h1, h2 = hj
    assert froude(h1, q) > 1.0 > froude(h2, q)
    assert abs(h2 - 0.5 * h1 * (math.sqrt(1 + 8 * froude(h1, q) ** 2) - 1)) <= 1e-9 * h2


# ----------------------------------------------------------------- Thacker

TH = dict(a=1.0, h0=0.5, eta=0.5, L=4.0, g=G)


def _thacker_residuals(x, t, d):
    a, h0, L, g = TH["a"], TH["h0"], TH["L"], TH["g"]

    def flux(xx, tt):
        h, hu = exact.thacker_planar(xx, tt, **TH)
        return h, hu, hu ** 2 / h + 0.5 * g * h ** 2

    h, hu, _ = flux(x, t)
    hp, hup, _ = flux(x, t + d)
    hm, hum, _ = flux(x, t - d)
    _, qxp, fxp = flux(x + d, t)
    _, qxm, fxm = flux(x - d, t)
    zx = 2 * h0 * (x - 0.5 * L) / a ** 2
    r_mass = (hp - hm) / (2 * d) + (qxp - qxm) / (2 * d)
    r_mom = (hup - hum) / (2 * d) + (fxp - fxm) / (2 * d) + g * h * zx
    return np.max(np.abs(r_mass)), np.max(np.abs(r_mom))


def test_thacker_pde_residual_second_order():
    T = exact.thacker_period(TH["a"], TH["h0"], TH["g"])
    omega = 2 * math.pi / T
    for t in (0.13 * T, 0.41 * T, 0.77 * T):
        centre = 0.5 * TH["L"] + TH["eta"] * math.cos(omega * t)
        x = centre + np.linspace(-0.6, 0.6, 25) * TH["a"]  # well inside the wet zone
        res = [_thacker_residuals(x, t, d) for d in (2e-2, 1e-2, 5e-3)]
        for k in range(2):  # mass, momentum
            r = [rr[k] for rr in res]
            assert r[0] < 0.1
            for r_big, r_small in zip(r, r[1:]):
                assert 3.5 < r_big / r_small < 4.5


def test_thacker_mass_wet_zone_and_period():
    a, h0, eta, L = TH["a"], TH["h0"], TH["eta"], TH["L"]
    T = exact.thacker_period(a, h0, G)
    assert abs(T - 2 * math.pi * a / math.sqrt(2 * G * h0)) < 1e-15
    x = np.linspace(0.0, L, 400_001)
    masses = []
    for t in np.linspace(0.0, T, 9):
        h, hu = exact.thacker_planar(x, t, **TH)
        assert np.all(h >= 0.0)
        masses.append(trapz(h, x))
        c = L / 2 + eta * math.cos(2 * math.pi * t / T)
        wet = h > 0
        assert abs(x[wet].min() - (c - a)) <= 2e-5 and abs(x[wet].max() - (c + a)) <= 2e-5
        u = -eta * (2 * math.pi / T) * math.sin(2 * math.pi * t / T)
        np.testing.assert_allclose(hu[wet], h[wet] * u, rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(masses, 4 * h0 * a / 3, rtol=1e-6)
    # periodic in time
    h0_, hu0 = exact.thacker_planar(x, 0.3, **TH)
    h1_, hu1 = exact.thacker_planar(x, 0.3 + T, **TH)
    np.testing.assert_allclose(h1_, h0_, atol=1e-12)
    np.testing.assert_allclose(hu1, hu0, atol=1e-12)


def test_thacker_topography():
    x = np.array([1.0, 2.0, 3.0])
    np.testing.assert_allclose(exact.thacker_topography(x), [0.0, -0.5, 0.0], atol=1e-15)


# ------------------------------------------------------------- lake at rest

def test_lake_at_rest():
    x = np.linspace(0.0, 25.0, 501)
    z = exact.bump_topography(x)
    for H0 in (0.5, 0.1, -0.1):
        h, hu = exact.lake_at_rest(x, H0, z)
        assert h.dtype == np.float64 and np.all(h >= 0.0)
        np.testing.assert_array_equal(hu, 0.0)
        wet = z < H0
        np.testing.assert_allclose(h[wet] + z[wet], H0, rtol=0, atol=1e-15)
        assert np.all(h[~wet] == 0.0)
    h, _ = exact.lake_at_rest(x, 0.1, z)
    assert np.any(h == 0.0) and np.any(h > 0.0)


# --------------------------------------------------------------- friction (SWASHES section 4)

@pytest.mark.parametrize("kind", ["subcritical", "supercritical", "transcritical"])
def test_macdonald_bed_makes_h_a_steady_flow(kind):
    """Independent check of the construction: finite differences of the momentum function
    M = q^2/h + g h^2/2 and of the integrated bed satisfy M' + g h Z' + g n^2 q^2 / h^(7/3) = 0."""
    q, n = 2.0, 0.033
    x = np.linspace(1.0, 999.0, 2001)
    x = x[np.abs(x - 600.0) > 2.0]
    d = 1e-3
    Z = lambda xx: exact.macdonald_topography(xx, kind, q, n)
    h = lambda xx: exact.macdonald_steady(xx, kind, q, n)[0]
    M = lambda xx: q * q / h(xx) + 0.5 * G * h(xx) ** 2
    dM = (M(x + d) - M(x - d)) / (2 * d)
    dZ = (Z(x + d) - Z(x - d)) / (2 * d)
    hx = h(x)
    residual = dM + G * hx * dZ + G * n * n * q * q / hx ** (7.0 / 3.0)
    assert np.abs(residual).max() <= 1e-6 * G * hx.max()
    assert exact.macdonald_topography(np.array([1000.0]), kind, q, n)[0] == 0.0
    hc = (q * q / G) ** (1.0 / 3.0)
    if kind == "subcritical":
        assert hx.min() > hc
    if kind == "supercritical":
        assert hx.max() < hc


def test_macdonald_transcritical_crosses_critical_and_jumps_by_momentum():
    q, hc = 2.0, (4.0 / G) ** (1.0 / 3.0)
    h = lambda xx: exact.macdonald_steady(np.asarray(xx, float), "transcritical", q)[0]
    assert abs(h([300.0])[0] - hc) <= 1e-14 * hc
    below, above = h([600.0 - 1e-9])[0], h([600.0])[0]
    assert below < hc < above
    M = lambda hh: q * q / hh + 0.5 * G * hh * hh
    assert abs(M(below) - M(above)) <= 1e-9 * M(above)
    Z = exact.macdonald_topography(np.array([600.0 - 1e-7, 600.0 + 1e-7]), "transcritical", q)
    assert abs(Z[1] - Z[0]) <= 1e-6                 # the bed is continuous at the jump


def test_sampson_solves_the_equations_with_linear_friction():
    """Finite-difference residuals of mass and momentum (with -tau hu) in the wet interior,
    at random times and places; and the damped velocity u = B e^(-tau t/2) sin(s t)."""
    rng = np.random.default_rng(3)
    a, h0, tau, B, L = 3000.0, 10.0, 1e-3, 5.0, 10000.0
    f = lambda xx, tt: exact.sampson(xx, tt, a, h0, tau, B, L, G)
    for t in rng.uniform(10.0, 6000.0, 5):
        x = rng.uniform(0.0, L, 200)
        h, hu = f(x, t)
        wet = h > 1.0
        x = x[wet]
        dt, dx = 1e-2, 1e-2
        ht = (f(x, t + dt)[0] - f(x, t - dt)[0]) / (2 * dt)
        qt = (f(x, t + dt)[1] - f(x, t - dt)[1]) / (2 * dt)
        flux = lambda xx: f(xx, t)[1]
        mom = lambda xx: f(xx, t)[1] ** 2 / f(xx, t)[0] + 0.5 * G * f(xx, t)[0] ** 2
        Zx = (exact.sampson_topography(x + dx, a, h0, L) - exact.sampson_topography(x - dx, a, h0, L)) / (2 * dx)
        r1 = ht + (flux(x + dx) - flux(x - dx)) / (2 * dx)
        r2 = qt + (mom(x + dx) - mom(x - dx)) / (2 * dx) + G * f(x, t)[0] * Zx + tau * f(x, t)[1]
        assert np.abs(r1).max() <= 1e-6 and np.abs(r2).max() <= 1e-4
    assert exact.sampson(np.array([L / 2]), 0.0, a, h0, tau, B, L, G)[1][0] == 0.0


def test_dressler_is_the_first_order_correction_of_ritter():
    """The PDE residual (with Chezy friction -g u^2/(C^2 h) in the velocity equation) of
    Dressler's solution behind the tip is O(1/C^4): doubling C divides it by about 16 while
    the friction term itself only drops 4 times; and it equals Ritter as C -> infinity."""
    hl, x0, t = 6.0, 1000.0, 20.0
    res = []
    for C in (80.0, 160.0):
        x = np.linspace(x0 - 0.9 * t * math.sqrt(G * hl), x0 + 0.5 * t * math.sqrt(G * hl), 50)
        f = lambda xx, tt: exact.dressler(xx, tt, hl, x0, C)
        d = 1e-4
        h = f(x, t)[0]
        u = f(x, t)[1] / h
        U = lambda xx, tt: f(xx, tt)[1] / f(xx, tt)[0]
        ht = (f(x, t + d)[0] - f(x, t - d)[0]) / (2 * d)
        hx = (f(x + d, t)[0] - f(x - d, t)[0]) / (2 * d)
        ut = (U(x, t + d) - U(x, t - d)) / (2 * d)
        ux = (U(x + d, t) - U(x - d, t)) / (2 * d)
        r = np.abs(ut + u * ux + G * hx + G * u * u / (C * C * h)).max() + np.abs(ht + h * ux + u * hx).max()
        res.append(r)
    assert res[0] / res[1] > 10.0, res
    x = np.linspace(800.0, 1100.0, 7)
    ritter = exact.dam_break(x, t, hl, 0.0, x0, G)[0]
    assert np.abs(exact.dressler(x, t, hl, x0, 1e7)[0] - ritter).max() <= 1e-6


def test_rain_on_slope_discharge_is_rate_times_distance():
    x = np.linspace(0.0, 100.0, 11)
    assert exact.rain_on_slope_discharge(x, 5e-4)[-1] == pytest.approx(5e-4 * 100.0)
    h = exact.rain_on_slope_kinematic_depth(x, 5e-4, 0.05, 0.033)
    q = h ** (5.0 / 3.0) * math.sqrt(0.05) / 0.033             # Manning normal flow
    np.testing.assert_allclose(q, 5e-4 * x, rtol=1e-12, atol=1e-15)
