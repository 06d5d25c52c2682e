"""Grid-hydro references for the 2D flows: an adapter to pyro (PyPI ``pyro-hydro``).

pyro (Zingale et al., pyro: a python hydro code for teaching and prototyping) is a maintained
finite-volume code for the compressible Euler equations on a uniform Cartesian grid. This module
runs it on any 2D initial state given as a point profile ``(x, y) -> (rho, v_x, v_y, p)``
through pyro's API for custom problems (``Pyro.add_problem``), as exact cell averages (a tensor
Gauss-Legendre rule per cell), records a scalar ``metric(x, y, v_y, dA)`` of the cells after
every step, and stores density maps at given times. It knows no problem: the caller (the KH
problem, :func:`meshless.problems.kh.grid_reference`) passes the profile, the metric and the
name of the cached files.

The results are cached: the package ships some (``meshless/reference/data/NAME_*.npz``, M(t) on
a 0.01 grid in t and float32 density maps), and new resolutions are written to the user cache
(``$MESHLESS_CACHE`` or ``~/.cache/meshless``). Only a resolution found in neither needs pyro,
the optional extra ``grid`` (``pip install -e ".[grid]"``).

Functions
---------
:func:`reference`
    the metric's curve and density maps at one resolution (cached / shipped / computed).
:func:`convergence`
    relative difference of two references' curves up to a time.
:func:`run_pyro`
    one pyro run (needs pyro).
:func:`cell_averages`
    (rho, rho v_x, rho v_y, E) cell averages of a point profile.

The McNally et al. (2012) Kelvin-Helmholtz references (shipped at 128 and 192 cells) and the
command that regenerates them live with the problem, :mod:`meshless.problems.kh`.
"""
from __future__ import annotations

import os
import pathlib
import time

import numpy as np

__all__ = ["REQUIREMENT", "DEFAULT_SOLVER", "DT_RECORD", "reference", "convergence", "run_pyro",
           "cell_averages", "have_pyro", "data_dir", "cache_dir", "file_name"]

#: the requirement line of the optional extra ``grid``
REQUIREMENT = "pyro-hydro>=4.5"
#: pyro solver used for the references (unsplit CTU piecewise-linear Godunov scheme, HLLC)
DEFAULT_SOLVER = "compressible"
#: spacing of the stored metric curve
DT_RECORD = 0.01

_INSTALL_HINT = ('pyro is not installed: this grid reference needs the optional extra "grid" '
                 '(pip install -e ".[grid]", i.e. ' + REQUIREMENT + ')')


def have_pyro() -> bool:
    """True when pyro (``pyro-hydro``) can be imported."""
    try:
        import pyro.pyro_sim  # noqa: F401
    except Exception:          # pragma: no cover - depends on the environment
        return False
    return True


def data_dir() -> pathlib.Path:
    """Folder of the shipped reference data (``meshless/reference/data``)."""
    return pathlib.Path(__file__).resolve().parent / "data"


def cache_dir() -> pathlib.Path:
    """User cache for new resolutions: ``$MESHLESS_CACHE/grid`` or ``~/.cache/meshless/grid``."""
    root = os.environ.get("MESHLESS_CACHE")
    base = pathlib.Path(root) if root else pathlib.Path.home() / ".cache" / "meshless"
    return base / "grid"


def file_name(name, resolution, solver=DEFAULT_SOLVER):
    """The cache file of reference ``name`` at ``resolution``: ``NAME_SOLVER_nN.npz``."""
    return f"{name}_{solver}_n{int(resolution)}.npz"


# ------------------------------------------------------------------------------ pyro problem

def _gauss(order=4):
    xi, w = np.polynomial.legendre.leggauss(order)
    return 0.5 * xi, 0.5 * w                    # on [-1/2, 1/2], weights summing to 1


def cell_averages(profile, xc, yc, dx, dy, gamma, order=4):
    """Cell averages of (rho, rho v_x, rho v_y, E) of the point profile ``profile``.

    Tensor Gauss-Legendre rule of ``order`` points per axis over each cell (exact to round-off
    for a profile smooth on the cell scale; the McNally KH profile, smooth on L = 0.025, needs
    4 points per axis for dx <= 1/64); E = p/(gamma-1) + rho |v|^2 / 2 at each point.

    Parameters
    ----------
    profile : callable (x, y) -> (rho, vx, vy, p), arrays of the shape of x and y
    xc, yc : arrays of cell centres (same shape)
    dx, dy : cell sizes
    gamma : ratio of specific heats

    Examples
    --------
    >>> import numpy as np
    >>> uniform = lambda x, y: (np.ones_like(x), 0.5 + 0 * x, 0 * x, np.full_like(x, 2.0))
    >>> [round(float(a[0]), 12) for a in cell_averages(uniform, np.array([0.5]),
    ...                                               np.array([0.5]), 0.1, 0.1, gamma=2.0)]
    [1.0, 0.5, 0.0, 2.125]
    """
    xi, w = _gauss(order)
    out = [np.zeros_like(xc, dtype=float) for _ in range(4)]
    for a, wa in zip(xi, w):
        for b, wb in zip(xi, w):
            rho, vx, vy, p = profile(xc + a * dx, yc + b * dy)
            ww = wa * wb
            out[0] += ww * rho
            out[1] += ww * rho * vx
            out[2] += ww * rho * vy
            out[3] += ww * (p / (gamma - 1.0) + 0.5 * rho * (vx * vx + vy * vy))
    return out


def _initial(profile):
    """A pyro problem function filling every cell (ghosts too) with ``profile``'s averages."""
    def init(my_data, rp):
        g = my_data.grid
        dens, xmom = my_data.get_var("density"), my_data.get_var("x-momentum")
        ymom, ener = my_data.get_var("y-momentum"), my_data.get_var("energy")
        r, mx, my, E = cell_averages(profile, np.asarray(g.x2d), np.asarray(g.y2d), g.dx, g.dy,
                                     gamma=rp.get_param("eos.gamma"))
        dens[:, :] = r
        xmom[:, :] = mx
        ymom[:, :] = my
        ener[:, :] = E
    return init


def _cell_fields(sim):
    d = sim.cc_data
    g = d.grid
    rho = np.asarray(d.get_var("density").v())
    vy = np.asarray(d.get_var("y-momentum").v()) / rho
    x = np.asarray(g.x2d.v())
    y = np.asarray(g.y2d.v())
    return x, y, rho, vy, g.dx * g.dy


def _measure(sim, metric):
    x, y, rho, vy, dA = _cell_fields(sim)
    return float(metric(x.ravel(), y.ravel(), vy.ravel(), np.full(x.size, dA)))


def run_pyro(resolution, profile, metric, gamma, t_end, map_times=(), solver=DEFAULT_SOLVER,
             threads=1, cfl=None, options=None, progress=False, label="problem"):
    """Run pyro on the periodic unit square at ``resolution`` x ``resolution`` cells.

    The initial state is ``profile``'s exact cell averages (:func:`cell_averages`); pyro's
    defaults otherwise (``compressible``: unsplit CTU, 4th-order MC-limited slopes, HLLC, CFL
    0.8, artificial viscosity 0.1). ``metric(x, y, v_y, dA)`` (cell centres, v_y = <rho v_y> /
    <rho> and the cell areas, flattened) is measured after every step and interpolated linearly
    onto t = 0, 0.01, ..., ``t_end``; the steps land exactly on ``map_times``, where the
    density map is stored.

    Returns
    -------
    dict
        ``t`` (K,), ``M`` (K,: the metric), ``t_steps``, ``M_steps`` (every step), ``maps``
        (len(map_times), n, n) float32 indexed [time, x, y], ``map_times``, ``resolution``,
        ``solver``, ``steps``, ``cpu_s``, ``pyro_version``.

    Raises
    ------
    ImportError
        Without pyro (the message says how to install the extra).
    """
    if not have_pyro():
        raise ImportError(_INSTALL_HINT)
    import numba
    import pyro
    from pyro.pyro_sim import Pyro

    n = int(resolution)
    if n < 16:
        raise ValueError(f"resolution={resolution!r}: use at least 16 cells per side (e.g. 128)")
    old_threads = numba.get_num_threads()
    numba.set_num_threads(max(1, min(int(threads), old_threads)))
    try:
        p = Pyro(solver)
        p.add_problem(f"meshless_{label}", _initial(profile))
        inputs = {"mesh.nx": n, "mesh.ny": n, "mesh.xmin": 0.0, "mesh.xmax": 1.0,
                  "mesh.ymin": 0.0, "mesh.ymax": 1.0,
                  "mesh.xlboundary": "periodic", "mesh.xrboundary": "periodic",
                  "mesh.ylboundary": "periodic", "mesh.yrboundary": "periodic",
                  "eos.gamma": float(gamma), "driver.tmax": float(t_end),
                  "driver.max_steps": 10 ** 8, "driver.verbose": 0, "io.do_io": 0,
                  "vis.dovis": 0}
        if cfl is not None:
            inputs["driver.cfl"] = float(cfl)
        inputs.update(options or {})
        cwd = os.getcwd()
        tmp = pathlib.Path(os.environ.get("TMPDIR", "/tmp")) / f"meshless-pyro-{os.getpid()}"
        tmp.mkdir(parents=True, exist_ok=True)
        os.chdir(tmp)                   # pyro writes inputs.auto into the working directory
        try:
            p.initialize_problem(f"meshless_{label}", inputs_dict=inputs)
        finally:
            os.chdir(cwd)
        sim = p.sim
        c0 = time.process_time()
        ts, Ms = [0.0], [_measure(sim, metric)]
        maps = []
        map_times = tuple(float(t) for t in map_times if t <= t_end)
        stops = sorted(set(map_times) | {float(t_end)})
        for stop in stops:
            sim.tmax = stop
            while not sim.finished():
                p.single_step()
                ts.append(float(sim.cc_data.t))
                Ms.append(_measure(sim, metric))
                if progress and sim.n % 100 == 0:
                    print(f"pyro {solver} {label} n={n}: step {sim.n} t={sim.cc_data.t:.4f} "
                          f"M={Ms[-1]:.5g}", flush=True)
            if stop in map_times:
                maps.append(np.asarray(sim.cc_data.get_var("density").v(), dtype=np.float32).copy())
        cpu = time.process_time() - c0
    finally:
        numba.set_num_threads(old_threads)
    ts, Ms = np.asarray(ts), np.asarray(Ms)
    tg = np.round(np.arange(0.0, t_end + 0.5 * DT_RECORD, DT_RECORD), 10)
    return {"t": tg, "M": np.interp(tg, ts, Ms), "t_steps": ts, "M_steps": Ms,
            "maps": np.asarray(maps, dtype=np.float32), "map_times": np.asarray(map_times, float),
            "resolution": n, "solver": solver, "steps": int(sim.n), "cpu_s": float(cpu),
            "pyro_version": getattr(pyro, "__version__", "unknown")}


# ------------------------------------------------------------------------------ cache

def save(path, res, keep_steps=False):
    """Write a :func:`run_pyro` result to ``path`` (``.npz``, atomically)."""
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = {"t": res["t"], "M": res["M"], "maps": np.asarray(res["maps"], np.float32),
              "map_times": res["map_times"], "resolution": res["resolution"],
              "solver": np.asarray(res["solver"]), "steps": res["steps"], "cpu_s": res["cpu_s"],
              "pyro_version": np.asarray(res["pyro_version"])}
    if keep_steps:
        arrays.update(t_steps=res["t_steps"], M_steps=res["M_steps"])
    tmp = path.with_suffix(".tmp.npz")
    np.savez_compressed(tmp, **arrays)
    os.replace(tmp, path)
    return path


def _load(path):
    with np.load(path) as f:
        out = {k: f[k] for k in f.files}
    out["resolution"] = int(out["resolution"])
    out["solver"] = str(out["solver"])
    out["pyro_version"] = str(out["pyro_version"])
    out["steps"] = int(out["steps"])
    out["cpu_s"] = float(out["cpu_s"])
    out["path"] = str(path)
    return out


def reference(name, resolution, run=None, t_out=None, solver=DEFAULT_SOLVER, compute=True,
              shipped=()):
    """The grid reference ``name`` at ``resolution`` cells per side.

    Looked up in the shipped data (:func:`data_dir`), then in the user cache
    (:func:`cache_dir`), as :func:`file_name` ``(name, resolution, solver)``; otherwise
    computed by ``run(resolution, solver)`` (a :func:`run_pyro` call with the problem's
    profile and metric) and written to the cache when ``compute``.

    Parameters
    ----------
    name : str
        The reference's file stem (``"kh_mcnally"``).
    resolution : int
    run : callable (resolution, solver) -> dict, optional
        How to compute a missing resolution (None: it cannot be computed).
    t_out : float or array, optional
        Times at which to return the metric (linear interpolation of the 0.01-spaced curve)
        as ``M_out``.
    solver : str
        pyro solver name.
    compute : bool
        Run pyro when nothing is cached (False: raise instead).
    shipped : the resolutions the package ships (named in the error message).

    Returns
    -------
    dict
        ``t``, ``M`` (the curve), ``maps`` (len(map_times), n, n) float32 indexed [time, x, y]
        on cell centres x = (i + 1/2)/n, ``map_times``, ``resolution``, ``solver``, ``path``, and
        ``M_out`` when ``t_out`` is given.

    Raises
    ------
    ValueError
        When a resolution is neither shipped nor cached and pyro is missing (the message names
        the extra to install), ``compute`` is False or there is no ``run``.
    """
    fname = file_name(name, resolution, solver)
    for folder in (data_dir(), cache_dir()):
        if (folder / fname).exists():
            out = _load(folder / fname)
            break
    else:
        if not compute or run is None:
            raise ValueError(f"no cached grid reference {name} at resolution {resolution} "
                             f"(solver {solver}); shipped: {list(shipped)}; call with "
                             "compute=True to run pyro")
        if not have_pyro():
            raise ValueError(f"no cached grid reference {name} at resolution {resolution} "
                             f"(shipped: {list(shipped)}) and " + _INSTALL_HINT)
        out = _load(save(cache_dir() / fname, run(resolution, solver)))
    if t_out is not None:
        tt = np.asarray(t_out, dtype=float)
        if np.any(tt < out["t"][0]) or np.any(tt > out["t"][-1]):
            raise ValueError(f"t_out={t_out!r} outside the stored range [0, {out['t'][-1]}]")
        out["M_out"] = np.interp(tt, out["t"], out["M"])
    return out


def convergence(ra, rb, t_max):
    """max_{t <= t_max} |M_a(t) - M_b(t)| / M_b(t) between two references (b the finer).

    Returns
    -------
    dict
        ``max_rel``, ``t_at_max``, ``rel`` (array over the compared times), ``t``,
        ``resolutions``.
    """
    sel = rb["t"] <= t_max + 1e-12
    t = rb["t"][sel]
    Ma = np.interp(t, ra["t"], ra["M"])
    rel = np.abs(Ma - rb["M"][sel]) / rb["M"][sel]
    k = int(np.argmax(rel))
    return {"max_rel": float(rel[k]), "t_at_max": float(t[k]), "rel": rel, "t": t,
            "resolutions": (int(ra["resolution"]), int(rb["resolution"]))}
