"""The standing gravity wave of ``problems.free_surface(wave=...)`` for a scheme and its options:
the mode amplitude over the linear theory's and the rest of the top row, every eighth of a period.

    python tests/standing_wave.py SCHEME PERIODS [key=value ...]

e.g. ``python tests/standing_wave.py efg 1.5 hourglass=0.0`` or ``... spsph 1.5``; values are
Python literals (``av="{'alpha': 0.0, 'beta': 0.0}"``); ``p.NAME=value`` sets a parameter of
the problem (``p.n=64``). Default n = 32, a = 0.3 spacings, mode 1
(docs/problems-2d.md, "Standing wave"; docs/methods/efg-hydro.md sec. 7.1). Prints one line per
sample; a breakdown prints the engine's message. Not collected by pytest.
"""
import ast
import sys
import time

import numpy as np

from meshless import hydro, problems


def main(argv):
    scheme, periods = argv[0], float(argv[1])
    kw = {k: ast.literal_eval(v) for k, v in (a.split("=", 1) for a in argv[2:])}
    pkw = {"n": 32, "wave": 0.3}
    pkw.update({k[2:]: kw.pop(k) for k in list(kw) if k.startswith("p.")})
    prob = problems.get("free_surface", dim=2, **pkw)
    T = prob.params["wave_period"]
    times = list(np.linspace(0.0, periods * T, int(round(8 * periods)) + 1)[1:])
    t0 = time.perf_counter()
    try:
        res = hydro.run(prob, scheme=scheme, t_end=times[-1], snapshots=times, progress=False, **kw)
        snaps = res.snapshots
    except Exception as exc:  # a breakdown is a result here
        print(f"{scheme} {kw}: {type(exc).__name__}: {exc}")
        return
    print(f"{scheme} {kw}: {time.perf_counter() - t0:.1f} s")
    for t, s in snaps:
        m = prob.metrics["wave"](prob, s, t)
        print(f"t/T {t / T:.3f}  amplitude {m['wave_amplitude']:+.3f}  exact {m['wave_exact']:+.3f}"
              f"  rest of the top row {m['wave_noise_dx']:.4f} dx")


if __name__ == "__main__":
    main(sys.argv[1:])
