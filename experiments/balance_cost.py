"""Issue 22 item 7: the cost per particle-step of each balance on scenes of every kind.

Each scene is built once per balance, run for a first ``--steps`` (compiling), then timed over
``--repeats`` more runs of ``--steps`` steps each from its initial state (``reset``); the table
shows the median wall time per particle-step (ns) of each balance and its ratio to ``rest``,
all measured in one process, the balances alternating.

    python experiments/balance_cost.py [--n 3200] [--steps 400] [--repeats 5]
        [--balances rest,auto,moving] [--scenes step,bump,bowl,ritter,river]
"""
import argparse
import statistics
import time

import numpy as np

import sphsw_ti
from sphsw_ti import cases


def scenes(n):
    """name -> Simulation keywords (the default options but ``balance``)."""
    bump = lambda x: np.maximum(0.0, 0.2 - 0.05 * (x - 10.0) ** 2)
    a, h0 = 1.0, 0.5
    return {
        # a dam break over a bed step up onto water: the pairs at the step are carried
        "step": dict(domain=(-5.0, 5.0), topography=lambda x: np.where(x >= 0.0, 0.25, 0.0),
                     h0=lambda x: np.where(x < 0.0, 1.0, 0.15), hu0=0.0, bc="wall"),
        # the transcritical flow with a jump over the Goutal-Maurel bump (open ends)
        "bump": dict(domain=(0.0, 25.0), topography=bump,
                     h0=lambda x: np.maximum(0.33 - bump(x), 0.0), hu0=0.18,
                     bc=[{"discharge": 0.18}, {"height": 0.33}]),
        # Thacker's planar bowl: moving shorelines, dry areas
        "bowl": dict(domain=(-2.0, 2.0), topography=lambda x: h0 * (x / a) ** 2,
                     h0=lambda x: np.maximum(h0 * (1.0 - ((x + 0.25) / a) ** 2), 0.0), hu0=0.0,
                     bc="wall"),
        # a dam break onto a dry flat bed (the flat path)
        "ritter": dict(domain=(0.0, 50.0), topography=0.0,
                       h0=lambda x: np.where(x < 25.0, 1.0, 0.0), hu0=0.0, bc="wall"),
    }


def build(name, n, balance):
    if name == "river":
        case = cases.load(cases.find("river"))
        import dataclasses
        case = dataclasses.replace(case, options=dataclasses.replace(case.options, balance=balance))
        return case.simulation(n)
    return sphsw_ti.Simulation(n=n, balance=balance, **scenes(n)[name])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=3200)
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--balances", default="rest,auto,moving")
    ap.add_argument("--scenes", default="step,bump,bowl,ritter,river")
    args = ap.parse_args()
    sphsw_ti.init("cpu")
    balances = args.balances.split(",")
    print(f"| scene | {' | '.join(f'{b} ns/particle-step' for b in balances)} | "
          f"{' | '.join(f'{b} / rest' for b in balances if b != 'rest')} |")
    print("| --- " * (1 + 2 * len(balances) - 1) + "|")
    for name in args.scenes.split(","):
        sims = {b: build(name, args.n, b) for b in balances}
        for sim in sims.values():
            sim.run(1e9, max_steps=args.steps)
        walls = {b: [] for b in balances}
        for _ in range(args.repeats):
            for b, sim in sims.items():
                sim.reset()
                t0 = time.perf_counter()
                sim.run(1e9, max_steps=args.steps)
                walls[b].append((time.perf_counter() - t0) / (args.steps * sim.n) * 1e9)
        med = {b: statistics.median(w) for b, w in walls.items()}
        ratios = [f"{med[b] / med['rest']:.2f}" for b in balances if b != "rest"]
        print(f"| {name} | {' | '.join(f'{med[b]:.1f}' for b in balances)} | "
              f"{' | '.join(ratios)} |", flush=True)


if __name__ == "__main__":
    main()
