"""ydisph's relaxation: passes a step and what the result moves, by tolerance and by the
Chebyshev acceleration (docs/hydro.md "ydisph's relaxation", "The tolerance").

    NUMBA_NUM_THREADS=1 python tests/ydisph_relaxation_sweep.py [runs|soundwave|warm]

``runs``: Sod (720 particles, t = 0.2), KH 32^2 and Gresho 32^2 (t = 1) at (tol, chebyshev) in
(1e-10, False), (1e-10, True), (1e-6, False), with ``warm="last"`` (the start these were
measured with): mean passes a step, the error measure, the energy error, CPU s. ``soundwave``:
the conformance suite's 1D and 2D sound-wave orders at tol 1e-10 .. 1e-6 (the wave's relative
amplitude is 1e-6), for each warm start. ``warm``: Sod 720 to t = 0.15, KH and Gresho 32^2 to
t = 0.3 with ``warm="last"`` and ``"predict"`` on both engines: passes a step, whether the
engines agree bitwise, and how far the two starts' densities are apart. Not collected by pytest.
"""
import sys
import time

import numpy as np

from meshless import problems
from meshless.hydro.integrate import Simulation

SETTINGS = ((1e-10, False), (1e-10, True), (1e-6, False))


def runs():
    for case, t_end in (("sod", 0.2), ("kh", 1.0), ("gresho", 1.0)):
        prob = problems.get(case, n=360) if case == "sod" else problems.get(case, n=32)
        for tol, cheb in SETTINGS:
            sim = Simulation(prob, "ydisph", tol=tol, chebyshev=cheb, warm="last")
            t0 = time.process_time()
            sim.advance_to(t_end)
            cpu = time.process_time() - t0
            st = sim.output_state()
            if case == "sod":
                q = ("L1(rho)", prob.errors(st, t=t_end)["rho"])
            elif case == "kh":
                q = ("M(1)", prob.metrics["mode"](prob, st, 1.0)["M"])
            else:
                q = ("L1(v_phi)", prob.measure(st)["l1_vphi"])
            E = sim.log["energy"]
            print(f"{case:7s} tol {tol:.0e} chebyshev {cheb!s:5s}: passes a step "
                  f"{np.mean(sim.log['iterations']):6.2f}, {q[0]} {q[1]:.10g}, "
                  f"|dE|/E {abs(E[-1] / E[0] - 1):.3e}, {cpu:.1f} CPU s", flush=True)


def soundwave():
    from meshless.hydro.scheme import make
    from meshless.testing import conformance
    for warm in ("last", "predict"):
        for tol in (1e-10, 1e-9, 1e-8, 1e-7, 1e-6):
            t = conformance(make("ydisph", tol=tol, warm=warm),
                            properties=["soundwave_1d", "soundwave_2d"])
            print(f"warm {warm:7s} tol {tol:.0e}: sound-wave order 1D "
                  f"{t['soundwave_1d'].measured:.4f}, 2D {t['soundwave_2d'].measured:.4f}",
                  flush=True)


def warm():
    for case, t_end in (("sod", 0.15), ("kh", 0.3), ("gresho", 0.3)):
        prob = problems.get(case, n=360) if case == "sod" else problems.get(case, n=32)
        states = {}
        for w in ("last", "predict"):
            for engine in ("python", "compiled"):
                sim = Simulation(prob, "ydisph", warm=w, engine=engine)
                sim.advance_to(t_end)
                states[w, engine] = sim.output_state()
                if engine == "python":
                    passes = np.mean(sim.log["iterations"])
            same = all(np.array_equal(getattr(states[w, "python"], k),
                                      getattr(states[w, "compiled"], k)) for k in ("x", "v", "u", "rho"))
            print(f"{case:7s} warm {w:7s}: passes a step {passes:6.2f}, engines bitwise {same}",
                  flush=True)
        d = np.max(np.abs(states["predict", "python"].rho / states["last", "python"].rho - 1))
        print(f"{case:7s} max |rho_predict / rho_last - 1| {d:.2e}", flush=True)


if __name__ == "__main__":
    what = sys.argv[1:] or ["runs", "soundwave", "warm"]
    for w in what:
        {"runs": runs, "soundwave": soundwave, "warm": warm}[w]()
