"""The API reproducers of issue 25: each bad call and the one-line error it gets."""
import numpy as np, sphsw_ti, traceback
def attempt(name, f):
    try:
        f(); print(f"{name:18s} NO ERROR")
    except Exception as e:
        print(f"{name:18s} {type(e).__name__}: {str(e).splitlines()[0][:150]}  (lines={len(str(e).splitlines())})")
S = lambda **k: sphsw_ti.Simulation((0, 1), 50, **k)
attempt("ensemble_n_1e9", lambda: sphsw_ti.Ensemble([{}], n=10**9))
attempt("run_at", lambda: S().run(0.1, at=5.0, callback=lambda s: None))
attempt("ens_run_3", lambda: sphsw_ti.Ensemble([{}, {}], n=50).run([.1, .2, .3]))
attempt("scalars_bogus", lambda: sphsw_ti.Ensemble([{}, {}], n=50).scalars("bogus"))
attempt("far_field_1", lambda: S(bc="transmissive").set_far_field((1.0,)))
attempt("h0_none", lambda: S(h0=None))
attempt("h0_str", lambda: S(h0="1.0"))
attempt("h0_bytes", lambda: S(h0=b"1"))
attempt("rain_true", lambda: S(rain=True))
attempt("rain_1e300", lambda: S(rain=1e300))
attempt("infil_1e300", lambda: S(infiltration=1e300))
attempt("bc_height_1e300", lambda: S(bc=({"height": 1e300}, "wall")))
def reent():
    s = S(); s.run(0.2, callback=lambda s: s.run(0.25))
attempt("reentrant_run", reent)
def reset_cb():
    s = S(); s.run(0.2, callback=lambda s: s.reset())
attempt("reentrant_reset", reset_cb)
attempt("ens_every_1e-12", lambda: S().run(0.1, every=1e-12, callback=lambda s: None))
