"""Scenes shared by tests that compare backends or sweeps (importable from a subprocess)."""
import numpy as np


def bump(x):
    return 0.3 * np.exp(-((x - 6.0) / 1.5) ** 2)


def island(x):
    return 0.8 * np.exp(-((x - 6.0) / 1.0) ** 2)


SCENES = {
    # wet: a dam break over a bump between walls
    "wet": dict(domain=(0.0, 10.0), n=300, topography=bump,
                h0=lambda x: np.where(x < 4.0, 1.5, 0.4) - bump(x) * 0.0, bc="wall"),
    # wet/dry: a dam break against an emerged island, shorelines moving
    "wetdry": dict(domain=(0.0, 10.0), n=300, topography=island,
                   h0=lambda x: np.maximum(np.where(x < 4.0, 1.2, 0.5) - island(x), 0.0), bc="wall"),
}


# the runs compared across backends: the rest balance at order 1 and at order 2 with SSP-RK2,
# and the default at order 2 (balance="auto"; MUSCL–Hancock on a wet scene, SSP-RK2 on the
# wet/dry one)
RUNS = {"o1": dict(order=1, balance="rest"), "o2_ssprk2": dict(order=2, integrator="ssprk2", balance="rest"),
        "o2": dict(order=2)}


def run_scene(name, t_end=0.5, **options):
    import sphsw_ti
    kw = dict(SCENES[name])
    sim = sphsw_ti.Simulation(kw.pop("domain"), kw.pop("n"), **kw, **options)
    sim.run(t_end)
    st = sim.state()
    return {"h": st["h"], "hu": st["hu"], "steps": st["steps"], "backend": sim.backend,
            "assembly": sim.assembly, "loop": sim.loop, "integrator": sim.integrator}
