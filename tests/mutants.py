"""Mutation check: plant known bugs one at a time and make sure the tests catch every one.

Run from the repository root (it is a script, not a test module: pytest collects only
``test_*.py``)::

    python tests/mutants.py              # every mutant, prints one line each and the catch rate
    python tests/mutants.py -k balsara   # the mutants whose name contains "balsara"
    python tests/mutants.py --list       # names only
    python tests/mutants.py --all-failures -k mls   # run the whole test files, list every failure

First a baseline: the union of the listed test files runs once on an unmutated scratch copy and
must pass (so a "caught" below is the mutation's doing, not the environment's). Then for each
mutant the script copies ``meshless/``, ``tests/``, ``studies/``, ``pyproject.toml`` and
``README.md`` to a fresh scratch directory, replaces ``original`` by ``replacement`` in ``file`` (the snippet
must occur exactly once, else the script stops with an error naming it: a list that no longer
matches the code fails loudly instead of rotting), and runs
``python -m pytest -x -q -p no:cacheprovider TESTS`` there with ``PYTHONPATH`` = the scratch copy
and ``NUMBA_CACHE_DIR`` = a fresh temporary directory (numba caches must not leak between
mutants, or a mutant could run the unmutated compiled code). It first checks that the scratch
copy is the ``meshless`` actually imported there. A mutant is *caught* when pytest exits with
"tests failed" (exit code 1); a collection or usage error (2-5) stops the script.
Exit status: 0 when every mutant is caught, 1 otherwise.

Adding a mutant (new physics adds its own): append a ``Mutant`` to ``MUTANTS`` with

* ``name``: short and unique (``area-what``);
* ``file``: path from the repository root;
* ``original``: an exact snippet of that file, unique in it (include enough context);
* ``replacement``: the plausible bug (a wrong index, factor, sign, branch);
* ``tests``: the test files (or node ids) that must catch it; keep them few and fast (``-x``
  stops at the first failure, and each mutant recompiles every numba kernel it touches);
* ``why``: one line on what the bug is.

Then run ``python tests/mutants.py -k NAME``: it must print ``caught``. A mutant that is not
caught means a missing test (write it), or an equivalent mutant (the change does not alter any
result, e.g. a constant factor in Z that cancels in V = Z/y, or flipping the sign of one curl
component, which |curl v| cannot see: choose another).
"""
from __future__ import annotations

import argparse
import dataclasses
import os
import pathlib
import shutil
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
COPY = ("meshless", "tests", "studies")
FILES = ("pyproject.toml", "README.md")


@dataclasses.dataclass(frozen=True)
class Mutant:
    name: str
    file: str
    original: str
    replacement: str
    tests: tuple
    why: str


MUTANTS = [
    # ---- the four bugs of issue 12's table (each passed every test before it)
    Mutant("viscosity-balsara-curl-numerator", "meshless/hydro/viscosity.py",
           "return alpha * ad / (ad + abs(curl)",
           "return alpha * abs(curl) / (ad + abs(curl)",
           ("tests/test_switches.py", "tests/test_steploop.py"),
           "Balsara factor with |curl v| in the numerator instead of |div v|"),
    Mutant("zy-gradh-j-side-Zt-index", "meshless/hydro/sph/volume_element.py",
           "fj = AZ[j] * (Z[i] - Zt[i] * g[j])",
           "fj = AZ[j] * (Z[i] - Zt[j] * g[j])",
           ("tests/test_timestep.py",),
           "Zt[i] -> Zt[j] in the j-side grad-h term of the force loop"),
    Mutant("integrate-cfl-length-H", "meshless/hydro/stages.py",
           "h[i] = 0.5 * H[i]",
           "h[i] = H[i]",
           ("tests/test_timestep.py", "tests/test_steploop.py"),
           "CFL length h = H instead of H/2: the time step twice too large"),
    Mutant("mls-simpson-weight-halved", "meshless/mls.py",
           "+ 4.0 * _kernels.shape_d2(kid, dim, 0.5 * q)",
           "+ 2.0 * _kernels.shape_d2(kid, dim, 0.5 * q)",
           ("tests/test_mls.py",),
           "Simpson weight of w'/q near q = 0 halved (second derivatives at nodes)"),
    # ---- kernels
    Mutant("kernels-hankel-radius-unscaled", "meshless/kernels.py",
           "kr = kf[:, None] * r[None, :]",
           "kr = kf[:, None] * q[None, :]",
           ("tests/test_references_independent.py",),
           "Hankel transform with k q instead of k r (2D and Wendland transforms; the older "
           "test compared them with the same quadrature)"),
    Mutant("kernels-wendland-c4-2d-derivative", "meshless/kernels.py",
           "-56.0 / 3.0 * q * (1.0 + 5.0 * q) * a ** 5)",
           "-56.0 / 3.0 * q * (1.0 + 4.0 * q) * a ** 5)",
           ("tests/test_kernels.py",),
           "wrong polynomial in the Wendland C4 (2D/3D) derivative"),
    # ---- neighbours
    Mutant("neighbors-symmetric-cut-uses-own-H", "meshless/neighbors.py",
           "if crit == 2 or hq > h:",
           "if crit == 2:",
           ("tests/test_neighbors.py",),
           "symmetric pair list cut at r < H_i only (not max(H_i, H_j))"),
    # ---- MLS
    Mutant("mls-hessian-weight-term", "meshless/mls.py",
           "f = (wpp - gw) / (rj * rj) if rj > 0.0 else 0.0",
           "f = (wpp + gw) / (rj * rj) if rj > 0.0 else 0.0",
           ("tests/test_mls.py",),
           "sign error in the weight Hessian (w'' - w'/r) dx dx / r^2"),
    # ---- the (Z, y) kernel
    Mutant("zy-curl-component-index", "meshless/hydro/sph/volume_element.py",
           "c1 -= s * (v2 * d0 - v0 * d2)",
           "c1 -= s * (v2 * d0 - v0 * d1)",
           ("tests/test_switches.py",),
           "wrong separation component in the y component of curl v (3D only)"),
    Mutant("zy-dW-dH-sign", "meshless/hydro/sph/volume_element.py",
           "wh = dim * w + q * dw           # dW/dH = -ndw * wh",
           "wh = dim * w - q * dw           # dW/dH = -ndw * wh",
           ("tests/test_hydro_schemes.py",),
           "sign error in dW/dH (grad-h factor and H rate)"),
    # ---- viscosity
    Mutant("viscosity-mm97-tau-uses-H", "meshless/hydro/viscosity.py",
           "tau = 0.5 * H / (ell * max(c, 1e-300))",
           "tau = H / (ell * max(c, 1e-300))",
           ("tests/test_switches.py", "tests/test_steploop.py"),
           "Morris & Monaghan decay time with H instead of h = H/2"),
    Mutant("viscosity-signal-speed-sign", "meshless/hydro/sph/volume_element.py",
           "            if w < 0.0:\n                vs -= beta * w",
           "            if w < 0.0:\n                vs += beta * w",
           ("tests/test_switches.py", "tests/test_timestep.py"),
           "v_sig = c_i + c_j + beta w_ij (approaching pairs lower it)"),
    # ---- schemes
    Mutant("schemes-conductivity-half", "meshless/hydro/sph/schemes.py",
           'self.conductivity = float(self.params["alpha_u"])',
           'self.conductivity = 0.5 * float(self.params["alpha_u"])',
           ("tests/test_switches.py",),
           "ssph-ac conductivity coefficient halved"),
    Mutant("schemes-ydisph-relaxation-exponent", "meshless/hydro/sph/flavour.py",
           "zn = (1.0 - w) * Z[i] + w * E[i] ** a * (Z[i] / y[i]) ** (1.0 - a)",
           "zn = (1.0 - w) * Z[i] + w * E[i] ** a * (Z[i] / y[i]) ** (1.0 + a)",
           ("tests/test_hydro_schemes.py",),
           "wrong exponent in the ydisph relaxation (wrong fixed point)"),
    # ---- Riemann solver
    Mutant("riemann-shock-A-coefficient", "meshless/reference/riemann.py",
           "        a = 2.0 / ((g + 1.0) * rho_k)\n        b = (g - 1.0) / (g + 1.0) * p_k\n"
           "        q = math.sqrt(a / (p + b))",
           "        a = 2.0 / ((g - 1.0) * rho_k)\n        b = (g - 1.0) / (g + 1.0) * p_k\n"
           "        q = math.sqrt(a / (p + b))",
           ("tests/test_references_independent.py",),
           "A_K = 2/((gamma-1) rho_K) in the shock branch of the pressure function"),
    # ---- Galerkin boundary terms
    Mutant("galerkin-nitsche-load-sign", "meshless/galerkin/boundary.py",
           "f = f - np.asarray(Dn.T @ (w * k * g)).ravel()",
           "f = f + np.asarray(Dn.T @ (w * k * g)).ravel()",
           ("tests/test_galerkin_core.py",),
           "sign of the symmetric Nitsche term in the scalar load vector"),
    # ---- integrator
    Mutant("integrate-accel-bound", "meshless/hydro/stages.py",
           "d2 = cfl * np.sqrt(h[i] / an)",
           "d2 = cfl * h[i] / an",
           ("tests/test_timestep.py",),
           "acceleration time-step bound cfl h/|a| instead of cfl sqrt(h/|a|)"),
    # --- the new physics of issues 7 and 9 adds its own mutants
    Mutant("viscosity-density-of-the-scheme", "meshless/hydro/sph/flavour.py",
           'rho_av = ym if cfg.av_mass else rho',
           'rho_av = rho',
           ("tests/test_shocks.py::test_strong_shock_no_density_spike", "tests/test_steploop.py"),
           "the viscosity's rho_ij back to the scheme's m/V (the strong-shock bug of issue 7)"),
    Mutant("spsph-diffusion-sign", "meshless/hydro/sph/volume_element.py",
           "dyr = 2.0 * (y[i] - y[j]) / (y[i] + y[j])",
           "dyr = 2.0 * (y[j] - y[i]) / (y[i] + y[j])",
           ("tests/test_spsph.py",),
           "spsph's pseudo-density diffusion runs uphill (anti-diffusion)"),
    Mutant("mfm-flux-one-sided", "meshless/hydro/mfm/scheme.py",
           """        else:
            f[0] += fp0""",
           """        else:
            f[0] += 0.5 * fp0""",
           ("tests/test_mfm.py",),
           "mfm's face flux not antisymmetric (momentum no longer conserved)"),
    # --- issue 8: the compiled step loop and the pair list it leans on (the loop repeats the
    # Python step's glue, so the mutants above of that glue list tests/test_steploop.py too)
    Mutant("steploop-dH-rate-sign", "meshless/hydro/stages.py",
           "dH[i] = -k * dyt[i] / (1.0 + k * dyts[i])",
           "dH[i] = k * dyt[i] / (1.0 + k * dyts[i])",
           ("tests/test_steploop.py",),
           "dH/dt (the next Newton start) with the wrong sign (the one stage both engines call)"),
    Mutant("pairlist-1d-periodic-image", "meshless/neighbors.py",
           "    if periodic and d > 0.5 * L:\n        d = L - d\n    return d",
           "    if periodic and d > L:\n        d = L - d\n    return d",
           ("tests/test_steploop.py",),
           "the 1D builder without the minimum image: pairs across a periodic seam missing"),
    Mutant("pairlist-trusted-radius", "meshless/hydro/pairlist.py",
           "return self.Hs - np.sqrt(d2) - float(np.sqrt(np.max(d2)))",
           "return self.Hs - np.sqrt(d2)",
           ("tests/test_steploop.py",),
           "trusted radius without the other particles' displacement (neighbours can be missed)"),
    Mutant("force-once-mirror-side", "meshless/hydro/sph/volume_element.py",
           "                mir[q, 1] = fj * sj * vd",
           "                mir[q, 1] = fi * si * vd",
           ("tests/test_steploop.py",),
           "the single-threaded force pass hands row j row i's own pressure-work term"),
    Mutant("efg-scni-neighbour-side", "meshless/hydro/efg/cells.py",
           "np.concatenate([wn, -wn]), (rows, cols)",
           "np.concatenate([wn, -0.5 * wn]), (rows, cols)",
           ("tests/test_efg_hydro.py",),
           "efg's SCNI face integral not shared by the two cells of a face (sum_K b_IK != 0)"),
]


def _scratch(m: Mutant | None, base: pathlib.Path) -> pathlib.Path:
    work = base / "repo"
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "*.nbi", "*.nbc", ".pytest_cache")
    for d in COPY:
        shutil.copytree(ROOT / d, work / d, ignore=ignore)
    for f in FILES:
        shutil.copy2(ROOT / f, work / f)
    if m is None:
        return work
    path = work / m.file
    text = path.read_text(encoding="utf-8")
    n = text.count(m.original)
    if n != 1:
        raise SystemExit(f"mutant {m.name!r}: the snippet occurs {n} times in {m.file} (must be "
                         f"exactly once; update MUTANTS):\n{m.original}")
    path.write_text(text.replace(m.original, m.replacement), encoding="utf-8")
    return work


def _env(work: pathlib.Path, cache: pathlib.Path) -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(work) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    env["NUMBA_CACHE_DIR"] = str(cache)
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    return env


def _pytest(work, env, tests, stop_first=True):
    args = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *tests]
    if stop_first:
        args.insert(3, "-x")
    return subprocess.run(args, cwd=work, env=env, capture_output=True, text=True)


def _prepare(m, base):
    work = _scratch(m, base)
    env = _env(work, base / "numba-cache")
    where = subprocess.run([sys.executable, "-c", "import meshless; print(meshless.__file__)"],
                           cwd=work, env=env, capture_output=True, text=True)
    if pathlib.Path(where.stdout.strip()).resolve() != (work / "meshless" / "__init__.py").resolve():
        raise SystemExit(f"the scratch copy is not the meshless imported there "
                         f"({where.stdout.strip() or where.stderr.strip()})")
    return work, env


def baseline(tests) -> float:
    """Run ``tests`` on an unmutated copy; stop the script unless they all pass."""
    with tempfile.TemporaryDirectory(prefix="mutant-baseline-") as tmp:
        work, env = _prepare(None, pathlib.Path(tmp))
        t0 = time.perf_counter()
        proc = _pytest(work, env, tests)
        if proc.returncode != 0:
            raise SystemExit(f"baseline: the unmutated tests fail (exit {proc.returncode}); fix "
                             f"that first:\n{proc.stdout[-3000:]}\n{proc.stderr[-1000:]}")
        return time.perf_counter() - t0


def run_one(m: Mutant, verbose=False, all_failures=False) -> tuple[bool, float, str]:
    """(caught, seconds, the first failing test or pytest's last line) for one mutant."""
    with tempfile.TemporaryDirectory(prefix=f"mutant-{m.name}-") as tmp:
        work, env = _prepare(m, pathlib.Path(tmp))
        t0 = time.perf_counter()
        proc = _pytest(work, env, m.tests, stop_first=not all_failures)
        dt = time.perf_counter() - t0
        lines = [ln for ln in proc.stdout.splitlines() if ln.strip()]
        last = lines[-1] if lines else proc.stderr.strip()[-200:]
        if verbose:
            print(proc.stdout[-3000:])
        if proc.returncode not in (0, 1):
            raise SystemExit(f"mutant {m.name!r}: pytest exited {proc.returncode} (not a test "
                             f"failure):\n{proc.stdout[-2000:]}\n{proc.stderr[-2000:]}")
        failed = [ln.split(" - ")[0].removeprefix("FAILED ") for ln in lines
                  if ln.startswith("FAILED ")]
        info = ", ".join(failed) if all_failures else (failed[0] if failed else last)
        return proc.returncode == 1, dt, info


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("-k", default="", help="run only mutants whose name contains this (several: "
                    "comma-separated)")
    ap.add_argument("--list", action="store_true", help="list the mutants and exit")
    ap.add_argument("-v", action="store_true", help="print pytest's output")
    ap.add_argument("--all-failures", action="store_true",
                    help="run the listed test files to the end and list every failing test")
    ap.add_argument("--no-baseline", action="store_true",
                    help="skip the run of the unmutated tests (only when you just ran it)")
    args = ap.parse_args(argv)
    keys = [k for k in args.k.split(",")]          # -k a,b: the mutants matching any of them
    todo = [m for m in MUTANTS if any(k in m.name for k in keys)]
    names = [m.name for m in MUTANTS]
    if len(set(names)) != len(names):
        raise SystemExit("mutant names must be unique")
    if args.list:
        for m in todo:
            print(f"{m.name:40s} {m.file}: {m.why}")
        return 0
    caught = 0
    t0 = time.perf_counter()
    if not args.no_baseline and todo:
        union = sorted({t for m in todo for t in m.tests})
        dt = baseline(union)
        print(f"baseline   (unmutated, {len(union)} test files pass)          {dt:6.1f}s", flush=True)
    for m in todo:
        ok, dt, info = run_one(m, args.v, args.all_failures)
        caught += ok
        print(f"{'caught    ' if ok else 'NOT CAUGHT'} {m.name:40s} {dt:6.1f}s  {info}", flush=True)
    print(f"catch rate: {caught}/{len(todo)} ({100.0 * caught / max(len(todo), 1):.0f}%) in "
          f"{time.perf_counter() - t0:.0f} s")
    return 0 if caught == len(todo) else 1


if __name__ == "__main__":
    sys.exit(main())
