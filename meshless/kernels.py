"""Smoothing kernels with compact support H (W = 0 for r >= H), in 1, 2 and 3 dimensions.

Every kernel is W(r, H) = sigma_d / H^d  w(q),  q = r / H, with the shape functions w(q) and
normalisations sigma_d of Dehnen & Aly 2012 (MNRAS 425, 1068), Table 1:

=============  =====================================================  ==========  ===============  ===============
name           w(q) on 0 <= q < 1                                      sigma_1     sigma_2          sigma_3
=============  =====================================================  ==========  ===============  ===============
cubic (M4)     (1-q)^3_+ - 4 (1/2-q)^3_+                              8/3         80/(7 pi)        16/pi
quintic (M6)   (1-q)^5_+ - 6 (2/3-q)^5_+ + 15 (1/3-q)^5_+             243/40      15309/(478 pi)   2187/(40 pi)
wendland_c2    1D: (1-q)^3 (1+3q);  2D/3D: (1-q)^4 (1+4q)              5/4         7/pi             21/(2 pi)
wendland_c4    1D: (1-q)^5 (1+5q+8q^2);  2D/3D: (1-q)^6 (1+6q+35q^2/3) 3/2         9/pi             495/(32 pi)
wendland_c6    1D: (1-q)^7 (1+7q+19q^2+21q^3);                         55/32       78/(7 pi)        1365/(64 pi)
               2D/3D: (1-q)^8 (1+8q+25q^2+32q^3)
=============  =====================================================  ==========  ===============  ===============

The scalar functions :func:`shape` (w, w'), :func:`shape_d2` (w''), :func:`w_scalar`,
:func:`dw_scalar` and :func:`dw_dh_scalar` are numba ``njit`` functions dispatching on an integer
kernel id (:func:`kernel_id`), so hot loops elsewhere take ``(kid, dim)`` and call them directly;
``SIGMA[kid, dim - 1]`` is the normalisation.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

NAMES = ("cubic", "quintic", "wendland_c2", "wendland_c4", "wendland_c6")

_PI = np.pi
# sigma[kid, dim-1]
SIGMA = np.array([
    [8.0 / 3.0, 80.0 / (7.0 * _PI), 16.0 / _PI],
    [243.0 / 40.0, 15309.0 / (478.0 * _PI), 2187.0 / (40.0 * _PI)],
    [5.0 / 4.0, 7.0 / _PI, 21.0 / (2.0 * _PI)],
    [3.0 / 2.0, 9.0 / _PI, 495.0 / (32.0 * _PI)],
    [55.0 / 32.0, 78.0 / (7.0 * _PI), 1365.0 / (64.0 * _PI)],
])

#: breakpoints of the piecewise polynomial w(q) inside (0, 1), per kernel (for quadrature)
BREAKS = {0: (0.5,), 1: (1.0 / 3.0, 2.0 / 3.0), 2: (), 3: (), 4: ()}


def kernel_id(name: str) -> int:
    """Integer id of a kernel name, for the numba scalar functions."""
    try:
        return NAMES.index(name)
    except ValueError:
        raise ValueError(f"unknown kernel {name!r}; choose one of {', '.join(NAMES)}") from None


@njit(cache=True)
def shape(kid, dim, q):
    """Return (w(q), dw/dq) of the dimensionless kernel shape (module docstring table).

    W(r, H) = SIGMA[kid, dim-1] H^-dim w(r/H); numba hot loops call this directly.
    """
    if q >= 1.0:
        return 0.0, 0.0
    if kid == 0:
        a = 1.0 - q
        w = a * a * a
        dw = -3.0 * a * a
        if q < 0.5:
            b = 0.5 - q
            w -= 4.0 * b * b * b
            dw += 12.0 * b * b
        return w, dw
    if kid == 1:
        a = 1.0 - q
        w = a ** 5
        dw = -5.0 * a ** 4
        if q < 2.0 / 3.0:
            b = 2.0 / 3.0 - q
            w -= 6.0 * b ** 5
            dw += 30.0 * b ** 4
        if q < 1.0 / 3.0:
            b = 1.0 / 3.0 - q
            w += 15.0 * b ** 5
            dw -= 75.0 * b ** 4
        return w, dw
    a = 1.0 - q
    if kid == 2:
        if dim == 1:
            return a ** 3 * (1.0 + 3.0 * q), -12.0 * q * a * a
        return a ** 4 * (1.0 + 4.0 * q), -20.0 * q * a ** 3
    if kid == 3:
        if dim == 1:
            return a ** 5 * (1.0 + 5.0 * q + 8.0 * q * q), -14.0 * q * (1.0 + 4.0 * q) * a ** 4
        return (a ** 6 * (1.0 + 6.0 * q + 35.0 / 3.0 * q * q),
                -56.0 / 3.0 * q * (1.0 + 5.0 * q) * a ** 5)
    if dim == 1:
        return (a ** 7 * (1.0 + 7.0 * q + 19.0 * q * q + 21.0 * q ** 3),
                -6.0 * q * (3.0 + 18.0 * q + 35.0 * q * q) * a ** 6)
    return (a ** 8 * (1.0 + 8.0 * q + 25.0 * q * q + 32.0 * q ** 3),
            -22.0 * q * (1.0 + 7.0 * q + 16.0 * q * q) * a ** 7)


@njit(cache=True)
def shape_d2(kid, dim, q):
    """Second derivative w''(q) of the dimensionless kernel shapes (module docstring table).

    Derived by hand from the table in the module docstring (Dehnen & Aly 2012, Table 1);
    tests/test_mls.py checks it against finite differences of :func:`shape`.
    """
    if q >= 1.0:
        return 0.0
    a = 1.0 - q
    if kid == 0:
        w2 = 6.0 * a
        if q < 0.5:
            w2 -= 24.0 * (0.5 - q)
        return w2
    if kid == 1:
        w2 = 20.0 * a ** 3
        if q < 2.0 / 3.0:
            w2 -= 120.0 * (2.0 / 3.0 - q) ** 3
        if q < 1.0 / 3.0:
            w2 += 300.0 * (1.0 / 3.0 - q) ** 3
        return w2
    if kid == 2:
        if dim == 1:
            return -12.0 * a * (1.0 - 3.0 * q)
        return -20.0 * a * a * (1.0 - 4.0 * q)
    if kid == 3:
        if dim == 1:
            return -14.0 * a ** 3 * (1.0 + 3.0 * q - 24.0 * q * q)
        return -56.0 / 3.0 * a ** 4 * (1.0 + 4.0 * q - 35.0 * q * q)
    if dim == 1:
        return -6.0 * a ** 5 * (3.0 + 15.0 * q - 39.0 * q * q - 315.0 * q ** 3)
    return -22.0 * a ** 6 * (1.0 + 6.0 * q - 15.0 * q * q - 160.0 * q ** 3)


@njit(cache=True)
def w_scalar(kid, dim, r, H):
    """W(r, H) = sigma_d H^-d w(r/H)."""
    w, _ = shape(kid, dim, r / H)
    return SIGMA[kid, dim - 1] * w / H ** dim


@njit(cache=True)
def dw_scalar(kid, dim, r, H):
    """dW/dr = sigma_d H^-(d+1) w'(r/H)."""
    _, dw = shape(kid, dim, r / H)
    return SIGMA[kid, dim - 1] * dw / H ** (dim + 1)


@njit(cache=True)
def dw_dh_scalar(kid, dim, r, H):
    """dW/dH = -sigma_d H^-(d+1) [d w(q) + q w'(q)], q = r/H (the grad-h derivative)."""
    q = r / H
    w, dw = shape(kid, dim, q)
    return -SIGMA[kid, dim - 1] * (dim * w + q * dw) / H ** (dim + 1)


@njit(cache=True)
def _w_array(kid, dim, r, H, out, deriv):
    for n in range(r.size):
        if deriv == 0:
            out[n] = w_scalar(kid, dim, r[n], H[n])
        elif deriv == 1:
            out[n] = dw_scalar(kid, dim, r[n], H[n])
        else:
            out[n] = dw_dh_scalar(kid, dim, r[n], H[n])


def _eval(kid, dim, r, H, deriv):
    r = np.asarray(r, dtype=float)
    Hb = np.broadcast_to(np.asarray(H, dtype=float), r.shape)
    if np.any(Hb <= 0):
        raise ValueError(f"support radius H must be positive, got min H = {Hb.min()!r}")
    rf = np.ascontiguousarray(r).ravel()
    out = np.empty_like(rf)
    _w_array(kid, dim, rf, np.ascontiguousarray(Hb).ravel(), out, deriv)
    return out.reshape(r.shape)


def unit_ball_volume(dim: int) -> float:
    """Volume of the unit ball in ``dim`` dimensions: 2, pi, 4 pi / 3."""
    return (2.0, np.pi, 4.0 * np.pi / 3.0)[dim - 1]


@dataclass(frozen=True)
class Kernel:
    """A kernel of a given name and dimension; see the module docstring for the formulas.

    Examples
    --------
    >>> k = get("cubic", 1)
    >>> round(float(k.w(0.0, 1.0)), 12)      # sigma_1 (1 - 4/8) = 4/3
    1.333333333333
    """

    name: str
    dim: int

    @property
    def kid(self) -> int:
        return kernel_id(self.name)

    @property
    def sigma(self) -> float:
        return float(SIGMA[self.kid, self.dim - 1])

    def w(self, r, H):
        """Kernel value W(r, H)."""
        return _eval(self.kid, self.dim, r, H, 0)

    def dw(self, r, H):
        """Radial derivative dW/dr (r, H)."""
        return _eval(self.kid, self.dim, r, H, 1)

    def dw_dh(self, r, H):
        """Derivative with respect to the support radius, dW/dH (r, H)."""
        return _eval(self.kid, self.dim, r, H, 2)

    def grad(self, dx, r, H):
        """Gradient with respect to x_i of W(|x_i - x_j|, H): dW/dr dx / r (zero at r = 0).

        ``dx`` has shape (..., dim) and ``r`` shape (...).
        """
        dx = np.asarray(dx, dtype=float)
        r = np.asarray(r, dtype=float)
        dwr = self.dw(r, H)
        with np.errstate(invalid="ignore", divide="ignore"):
            f = np.where(r > 0, dwr / np.where(r > 0, r, 1.0), 0.0)
        return dx * f[..., None]

    def fourier(self, k, H):
        """Fourier transform W^(k) = integral W(|x|, H) exp(-i k.x) d^d x (so W^(0) = 1).

        B-splines (cubic, quintic) are analytic: in 1D the M_n spline of support radius H is the
        n-fold self-convolution of a box of width 2H/n, W^ = sinc(kH/n)^n, sinc(x) = sin(x)/x
        (Schoenberg 1946; Dehnen & Aly 2012 sec. 2); in 3D a radial function's transform follows
        from the 1D one of the same profile, F_3(k) = -(2 pi / k) dF_1/dk. Everything else (2D,
        Wendland kernels) uses the Hankel transform
        W^(k) = (2 pi)^{d/2} k^{1-d/2} int_0^H W(r) r^{d/2} J_{d/2-1}(kr) dr
        by Gauss-Legendre quadrature on the kernel's polynomial pieces (accurate to ~1e-13).
        """
        k = np.asarray(k, dtype=float)
        if self.name in ("cubic", "quintic") and self.dim in (1, 3):
            return _bspline_fourier(self, k, H)
        return _hankel(self, k, H)


def _sinc(x):
    return np.sinc(x / np.pi)


def _bspline_fourier(kern, k, H):
    n = 4 if kern.name == "cubic" else 6
    x = k * H / n
    if kern.dim == 1:
        return _sinc(x) ** n
    # The 3D profile w(r/H) has the 1D transform F1 = (H/sigma_1) sinc(x)^n, x = kH/n, so
    # F3 = -(2 pi/k) dF1/dk = -2 pi (H/sigma_1)(H^2/n) sinc(x)^(n-1) (x cos x - sin x)/x^3.
    s1 = SIGMA[kern.kid, 0]
    s3 = SIGMA[kern.kid, 2]
    small = np.abs(x) < 1e-2
    xs = np.where(small, 1.0, x)
    g = np.where(small, -1.0 / 3.0 + x ** 2 / 30.0 - x ** 4 / 840.0,
                 (xs * np.cos(xs) - np.sin(xs)) / xs ** 3)
    return -2.0 * np.pi * (s3 / H ** 3) * (H / s1) * (H ** 2 / n) * _sinc(x) ** (n - 1) * g


def _hankel(kern, k, H):
    from scipy.special import jv

    d = kern.dim
    kf = np.atleast_1d(np.abs(k)).ravel()
    edges = np.concatenate([[0.0], np.asarray(BREAKS[kern.kid]), [1.0]])
    kmax = float(kf.max()) * H if kf.size else 0.0
    npan = max(1, int(np.ceil(kmax / 8.0)))  # sub-panels so each holds a few oscillations
    xg, wg = np.polynomial.legendre.leggauss(40)
    res = np.zeros_like(kf)
    for a, b in zip(edges[:-1], edges[1:]):
        for s in range(npan):
            lo = a + (b - a) * s / npan
            hi = a + (b - a) * (s + 1) / npan
            q = 0.5 * (hi - lo) * xg + 0.5 * (hi + lo)
            r = q * H
            Wr = kern.w(r, H)
            wq = 0.5 * (hi - lo) * wg * H
            kr = kf[:, None] * r[None, :]
            if d == 1:
                integ = 2.0 * np.cos(kr)
            elif d == 2:
                integ = 2.0 * np.pi * r[None, :] * jv(0, kr)
            else:
                with np.errstate(invalid="ignore", divide="ignore"):
                    sincr = np.where(kr > 0, np.sin(kr) / np.where(kr > 0, kr, 1.0), 1.0)
                integ = 4.0 * np.pi * r[None, :] ** 2 * sincr
            res += (integ * (Wr * wq)[None, :]).sum(axis=1)
    return res.reshape(np.shape(k)) if np.ndim(k) else res[0]


def get(name: str, dim: int) -> Kernel:
    """Return the kernel ``name`` in ``dim`` dimensions.

    Parameters
    ----------
    name : {"cubic", "quintic", "wendland_c2", "wendland_c4", "wendland_c6"}
    dim : {1, 2, 3}
    """
    kernel_id(name)
    if dim not in (1, 2, 3):
        raise ValueError(f"kernel dimension must be 1, 2 or 3, got {dim!r}")
    return Kernel(name, int(dim))


def name_of(kernel, dim=None) -> str:
    """The kernel name of ``kernel``: a name (``"wendland_c4"``) or a :class:`Kernel` object
    (what :func:`get` returns), so every function taking ``kernel=`` accepts both.

    Parameters
    ----------
    kernel : str or Kernel
    dim : int, optional
        The dimension the caller works in: a Kernel object of another dimension is an error
        (its normalisation would not match).

    Raises
    ------
    ValueError
        An unknown name, another type, or a Kernel object of another dimension.

    Examples
    --------
    >>> name_of(get("wendland_c4", 2)), name_of("cubic")
    ('wendland_c4', 'cubic')
    """
    if isinstance(kernel, Kernel):
        if dim is not None and int(dim) != kernel.dim:
            raise ValueError(f"kernel {kernel.name!r} was made for {kernel.dim}D (kernels.get("
                             f"{kernel.name!r}, {kernel.dim})) but the positions are {dim}D: pass "
                             f"kernels.get({kernel.name!r}, {dim}) or just the name {kernel.name!r}")
        return kernel.name
    if isinstance(kernel, str):
        kernel_id(kernel)
        return kernel
    raise ValueError(f"kernel={kernel!r}: give a kernel name ({', '.join(NAMES)}) or the object "
                     "meshless.kernels.get(name, dim) returns")


# ---------------------------------------------------------------------- numba cache freshness
# numba's cache of a function (``cache=True``) is keyed by the source of the file that defines
# it, but a compiled function also holds the code of the njit functions it calls and the global
# arrays it reads (SIGMA) as they were when it was compiled: editing this module left every
# dependent module (estimators, neighbors, mls, particles, hydro/*, galerkin/*) running the old
# kernels from its cache. At import, this module hashes its own njit sources and SIGMA, and in
# every numba cache folder of the meshless package whose stamp differs deletes the cache files
# (*.nbi, *.nbc) of the other modules there, then writes the new stamp. The next call of a
# dependent recompiles it once. Set MESHLESS_NUMBA_CACHE_CHECK=0 to skip the check.
# The same holds between any two modules (the compiled driver in hydro/steploop.py holds the code
# of hydro/sph/flavour.py, hydro/stages.py, ...: editing flavour.py alone left the driver running
# the old evaluation while the Python step ran the new one), so the stamp also covers the text
# of every other module of the package that defines numba functions (:func:`package_numba_digest`).

_STAMP = "meshless-kernels-numba.sha1"


def numba_source_hash(module=None) -> str:
    """sha1 of the source of every numba-compiled function of ``module`` (default: this one)
    and of its SIGMA table: what a dependent's compiled code depends on."""
    import hashlib
    import inspect
    import sys

    mod = sys.modules[__name__] if module is None else module
    h = hashlib.sha1()
    for name in sorted(vars(mod)):
        obj = getattr(mod, name)
        py = getattr(obj, "py_func", None)
        if py is not None and getattr(py, "__module__", None) == mod.__name__:
            h.update(name.encode())
            h.update(inspect.getsource(py).encode())
    sig = getattr(mod, "SIGMA", None)
    if isinstance(sig, np.ndarray):
        h.update(sig.tobytes())
    return h.hexdigest()


def _cache_dirs(py_file):
    """Every folder numba may cache the functions of ``py_file`` in (that exists)."""
    import os

    from numba.core import caching, config

    def dummy():
        pass

    out = []
    classes = [caching.InTreeCacheLocator, caching.UserWideCacheLocator]
    if config.CACHE_DIR:
        classes.insert(0, caching.UserProvidedCacheLocator)
    for cls in classes:
        try:
            path = cls(dummy, py_file).get_cache_path()
        except Exception:   # noqa: BLE001 - a locator that cannot say: nothing to clear there
            continue
        if os.path.isdir(path) and path not in out:
            out.append(path)
    return out


def package_numba_digest(package_dir=None, own="kernels") -> str:
    """sha1 of :func:`numba_source_hash` and of the text of every other module under
    ``package_dir`` (default: the meshless package) that mentions ``njit``: any edit of a
    module with compiled code changes it (a stale dependent cache is then cleared)."""
    import hashlib
    import pathlib

    root = pathlib.Path(package_dir or pathlib.Path(__file__).resolve().parent)
    h = hashlib.sha1(numba_source_hash().encode())
    for p in sorted(root.rglob("*.py")):
        if p.parent == root and p.stem == own:
            continue
        try:
            text = p.read_bytes()
        except OSError:
            continue
        if b"njit" in text:
            h.update(str(p.relative_to(root)).encode())
            h.update(text)
    return h.hexdigest()


def clear_stale_dependent_caches(package_dir=None, own="kernels"):
    """Delete the numba cache files of the modules under ``package_dir`` (default: the meshless
    package) that were compiled against other kernel sources than the current ones.

    Returns the list of removed files. Folders that cannot be written are left alone.
    """
    import os
    import pathlib

    if os.environ.get("MESHLESS_NUMBA_CACHE_CHECK", "1") == "0":
        return []
    root = pathlib.Path(package_dir or pathlib.Path(__file__).resolve().parent)
    digest = package_numba_digest(root, own)
    removed = []
    for src_dir in sorted({p.parent for p in root.rglob("*.py")}):
        stems = {p.stem for p in src_dir.glob("*.py")} - ({own} if src_dir == root else set())
        for cdir in _cache_dirs(str(next(iter(src_dir.glob("*.py"))))):
            stamp = pathlib.Path(cdir) / _STAMP
            try:
                if stamp.is_file() and stamp.read_text().strip() == digest:
                    continue
                for f in os.listdir(cdir):
                    if f.endswith((".nbi", ".nbc")) and f.split(".", 1)[0] in stems:
                        try:
                            os.unlink(os.path.join(cdir, f))
                            removed.append(os.path.join(cdir, f))
                        except FileNotFoundError:
                            pass
                tmp = stamp.with_name(f".{_STAMP}.tmp{os.getpid()}")
                tmp.write_text(digest + "\n")
                os.replace(tmp, stamp)
            except OSError:
                continue
    return removed


try:
    clear_stale_dependent_caches()
except Exception:   # noqa: BLE001 - never let the freshness check break an import
    pass
