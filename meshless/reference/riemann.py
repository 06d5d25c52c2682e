"""Exact Riemann solver for the one-dimensional Euler equations of an ideal gas.

Implements Toro, *Riemann Solvers and Numerical Methods for Fluid Dynamics*
(3rd ed., Springer 2009), chapter 4:

* the pressure function ``f(p) = f_L(p) + f_R(p) + (v_R - v_L)`` (eqs. 4.5-4.8)
  and its derivative (eq. 4.37), solved for the star pressure by a bracketed
  Newton iteration (sect. 4.3.1) started from Toro's adaptive initial guess
  (sect. 4.3.2: PVRS, two-rarefaction or two-shock approximation);
* the star velocity (eq. 4.9) and star densities (sect. 4.4);
* sampling of the self-similar solution at ``S = (x - x0) / t`` including the
  rarefaction fans (sect. 4.5);
* vacuum generation when the pressure positivity condition (eq. 4.40) fails,
  sampled as two rarefactions bounded by vacuum fronts (sect. 4.6).

States are ``(rho, v, p)`` tuples. The public functions are :func:`star`,
:func:`sample`, :func:`wave_speeds` and :func:`pressure_function`; :func:`exact_star` is the
same star-state solver compiled by numba on scalar arguments, the one copy that both
:func:`star` and the faces of ``mfm`` (:mod:`meshless.hydro.mfm.riemann`) call.

Examples
--------
>>> from meshless.reference import riemann
>>> p, v = riemann.star((1.0, 0.0, 1.0), (0.125, 0.0, 0.1), 1.4)   # Sod
>>> round(p, 5), round(v, 5)
(0.30313, 0.92745)
"""
import math

import numpy as np
from numba import njit

__all__ = ["star", "sample", "wave_speeds", "pressure_function", "exact_star"]

#: Newton stops when the relative pressure change falls below this.
RTOL = 1e-14
#: Iteration cap (Toro's tests need < 10 iterations, extreme random data < 35).
MAXITER = 200
#: Toro's Q_user: above this pressure ratio the PVRS guess is not trusted.
Q_USER = 2.0
_EPS = float(np.finfo(float).eps)


# ----------------------------------------------------------------------------
# input checks
# ----------------------------------------------------------------------------
def _state(state, side):
    try:
        rho, v, p = (float(s) for s in state)
    except (TypeError, ValueError):
        raise ValueError(f"{side} state must be a (rho, v, p) tuple of three numbers, "
                         f"got {state!r}") from None
    for name, val in (("rho", rho), ("v", v), ("p", p)):
        if not np.isfinite(val):
            raise ValueError(f"{side} state has non-finite {name}={val!r}; pass finite values")
    if rho <= 0.0:
        raise ValueError(f"{side} density rho={rho!r} must be > 0 (vacuum initial states are "
                         f"not supported; use a small positive density)")
    if p <= 0.0:
        raise ValueError(f"{side} pressure p={p!r} must be > 0 (use a small positive pressure)")
    return rho, v, p


def _gamma(gamma):
    gamma = float(gamma)
    if not (np.isfinite(gamma) and gamma > 1.0):
        raise ValueError(f"gamma={gamma!r} must be a finite ratio of specific heats > 1")
    return gamma


def _sound(rho, p, gamma):
    return math.sqrt(gamma * p / rho)


# ----------------------------------------------------------------------------
# pressure function and star state
# ----------------------------------------------------------------------------
@njit(cache=True)
def _fk(p, rho_k, p_k, c_k, g):
    """f_K(p) and f_K'(p) for scalar p >= 0 (Toro eqs. 4.6-4.8, 4.37)."""
    if p > p_k:  # shock
        a = 2.0 / ((g + 1.0) * rho_k)
        b = (g - 1.0) / (g + 1.0) * p_k
        q = math.sqrt(a / (p + b))
        return (p - p_k) * q, q * (1.0 - 0.5 * (p - p_k) / (p + b))
    r = p / p_k
    if r == 0.0:  # vacuum limit of the rarefaction branch
        return -2.0 * c_k / (g - 1.0), math.inf
    # rarefaction, (p/p_K)^z - 1 written as expm1(z log(p/p_K)): no cancellation
    # for p near p_K or gamma near 1; the derivative's exponent is capped (it only
    # matters for p/p_K < 1e-300)
    lr = math.log(r)
    return (2.0 * c_k / (g - 1.0) * math.expm1((g - 1.0) / (2.0 * g) * lr),
            math.exp(min(-(g + 1.0) / (2.0 * g) * lr, 700.0)) / (rho_k * c_k))


def pressure_function(p, state, gamma):
    """Toro's single-side pressure function f_K(p) and its derivative.

    Implements Toro (2009) eqs. 4.6-4.8 (value) and 4.37 (derivative)::

        f_K = (p - p_K) sqrt(A_K / (p + B_K))                 p > p_K (shock)
        f_K = 2 c_K / (gamma-1) [(p/p_K)^((gamma-1)/(2 gamma)) - 1]   p <= p_K (rarefaction)
        A_K = 2 / ((gamma+1) rho_K),  B_K = (gamma-1)/(gamma+1) p_K

    The star pressure solves ``f_L(p) + f_R(p) + v_R - v_L = 0`` (eq. 4.5).

    Parameters
    ----------
    p : float
        Trial star pressure, > 0.
    state : tuple of float
        ``(rho_K, v_K, p_K)`` of the side K (left or right).
    gamma : float
        Ratio of specific heats, > 1.

    Returns
    -------
    f, dfdp : float
        ``f_K(p)`` and ``d f_K / dp``.

    Raises
    ------
    ValueError
        For a non-positive ``p``, ``rho_K`` or ``p_K``, or ``gamma <= 1``.
    """
    g = _gamma(gamma)
    rho_k, _, p_k = _state(state, "the")
    p = float(p)
    if not p > 0.0:
        raise ValueError(f"trial pressure p={p!r} must be > 0")
    return _fk(p, rho_k, p_k, _sound(rho_k, p_k, g), g)


@njit(cache=True)
def _p_two_rarefaction(rl, pl, cl, rr, pr, cr, dv, g):
    """Two-rarefaction pressure (Toro eq. 4.46); exact when both waves are fans."""
    z = (g - 1.0) / (2.0 * g)
    num = cl + cr - 0.5 * (g - 1.0) * dv
    return (num / (cl / pl ** z + cr / pr ** z)) ** (1.0 / z)


@njit(cache=True)
def _guess(rl, vl, pl, cl, rr, vr, pr, cr, g):
    """Toro's adaptive initial guess (sect. 4.3.2, routine GUESSP)."""
    dv = vr - vl
    p_pv = max(0.5 * (pl + pr) - 0.125 * dv * (rl + rr) * (cl + cr), 0.0)  # PVRS
    pmin = min(pl, pr)
    pmax = max(pl, pr)
    if pmax / pmin <= Q_USER and pmin <= p_pv <= pmax:
        return p_pv
    if p_pv < pmin:
        return _p_two_rarefaction(rl, pl, cl, rr, pr, cr, dv, g)
    # two-shock approximation evaluated at the PVRS pressure
    gl = math.sqrt(2.0 / ((g + 1.0) * rl) / (p_pv + (g - 1.0) / (g + 1.0) * pl))
    gr = math.sqrt(2.0 / ((g + 1.0) * rr) / (p_pv + (g - 1.0) / (g + 1.0) * pr))
    return (gl * pl + gr * pr - dv) / (gl + gr)


@njit(cache=True)
def _vacuum(cl, vl, cr, vr, g):
    """True when the pressure positivity condition (Toro eq. 4.40) fails."""
    return 2.0 * (cl + cr) / (g - 1.0) <= vr - vl


@njit(cache=True)
def _star_iterate(rl, vl, pl, rr, vr, pr, g):
    """(p*, v*, converged) for physical scalar states (the body of :func:`exact_star`)."""
    cl = math.sqrt(g * pl / rl)
    cr = math.sqrt(g * pr / rr)
    if _vacuum(cl, vl, cr, vr, g):
        return 0.0, 0.5 * (vl + 2.0 * cl / (g - 1.0) + vr - 2.0 * cr / (g - 1.0)), True
    dv = vr - vl
    # f is increasing and concave; keep a bracket [lo, hi] around the root so that
    # a Newton step leaving it is replaced by bisection.
    pmin = min(pl, pr)
    fl, dl = _fk(pmin, rl, pl, cl, g)
    fr, dr = _fk(pmin, rr, pr, cr, g)
    if fl + fr + dv >= 0.0:  # p* <= pmin: two rarefactions; eq. 4.46 is exact, polish it
        p = _p_two_rarefaction(rl, pl, cl, rr, pr, cr, dv, g)
        if p < 1e-290:  # p* at the edge of the float range: fans (almost) touch vacuum
            fl, dl = _fk(p, rl, pl, cl, g)
            fr, dr = _fk(p, rr, pr, cr, g)
            return p, 0.5 * (vl + vr) + 0.5 * (fr - fl), True
        lo = 0.0
        hi = pmin
    else:
        p = _guess(rl, vl, pl, cl, rr, vr, pr, cr, g)
        lo = pmin
        hi = max(pl, pr, p)
        for _ in range(2100):               # doubling covers the whole float range
            fl, dl = _fk(hi, rl, pl, cl, g)
            fr, dr = _fk(hi, rr, pr, cr, g)
            if fl + fr + dv >= 0.0:
                break
            lo = hi
            hi = 2.0 * hi
    p = min(max(p, lo), hi)
    converged = False
    for _ in range(MAXITER):
        fl, dl = _fk(p, rl, pl, cl, g)
        fr, dr = _fk(p, rr, pr, cr, g)
        val = fl + fr + dv
        if val == 0.0:
            converged = True
            break
        if val < 0.0:
            lo = p
        else:
            hi = p
        if abs(val) <= 4.0 * _EPS * (abs(fl) + abs(fr) + abs(dv)):
            converged = True
            break  # residual at round-off level: no further progress possible
        p_new = p - val / (dl + dr)
        if abs(p_new - p) <= RTOL * p:  # converged (checked before the bracket test,
            p = min(max(p_new, lo), hi)  # a sub-ulp step must not trigger bisection)
            converged = True
            break
        if not lo < p_new < hi:
            p_new = 0.5 * (lo + hi)
        p = p_new
        if hi - lo <= RTOL * hi:
            converged = True
            break
    fl, dl = _fk(p, rl, pl, cl, g)
    fr, dr = _fk(p, rr, pr, cr, g)
    return p, 0.5 * (vl + vr) + 0.5 * (fr - fl), converged  # Toro eq. 4.9


@njit(cache=True)
def exact_star(rl, vl, pl, rr, vr, pr, g):
    """(p*, v*) of the exact Riemann problem for scalar states, compiled (numba).

    The solver of :func:`star` (same iteration, tolerances and vacuum rule), callable from
    numba code (the faces of ``mfm``). No argument checks beyond physicality: a density or
    pressure that is not > 0 returns ``(-1.0, 0.0)`` so a caller can fall back.
    """
    if not (rl > 0.0 and rr > 0.0 and pl > 0.0 and pr > 0.0):
        return -1.0, 0.0
    p, v, _ = _star_iterate(rl, vl, pl, rr, vr, pr, g)
    return p, v


def _solve(left, right, g):
    """Star pressure and velocity; (0, mean front speed) for vacuum generation."""
    rl, vl, pl = left
    rr, vr, pr = right
    p, v, converged = _star_iterate(rl, vl, pl, rr, vr, pr, g)
    if not converged:  # pragma: no cover - safeguarded Newton always converges
        raise RuntimeError(f"Riemann star pressure did not converge in {MAXITER} iterations "
                           f"(left={left}, right={right}, gamma={g})")
    return float(p), float(v)


def star(left, right, gamma):
    """Star-region pressure and velocity of the exact Riemann problem.

    Solves ``f_L(p) + f_R(p) + v_R - v_L = 0`` (Toro 2009 eqs. 4.5-4.8) by Newton's
    method (sect. 4.3.1) safeguarded by bisection on a bracket, to a relative
    pressure change of ``RTOL = 1e-14`` (or a residual at round-off level). If
    ``f(min(p_L, p_R)) >= 0`` both waves are rarefactions and the two-rarefaction
    formula (eq. 4.46) is exact; it is the starting value. Otherwise Newton starts
    from Toro's adaptive guess (sect. 4.3.2: PVRS when ``p_max/p_min <= 2`` and the
    PVRS value lies between the data, else the two-rarefaction or two-shock
    approximation) inside the bracket ``(min(p_L, p_R), hi)``. Finally
    ``v* = (v_L + v_R)/2 + (f_R(p*) - f_L(p*))/2`` (eq. 4.9).

    Parameters
    ----------
    left, right : tuple of float
        ``(rho, v, p)`` left and right of the initial discontinuity; any velocities.
    gamma : float
        Ratio of specific heats, > 1.

    Returns
    -------
    p_star, v_star : float
        Pressure and velocity between the two nonlinear waves. If the data
        generate vacuum (pressure positivity condition, eq. 4.40, violated)
        ``p_star = 0`` and ``v_star`` is the mean of the two vacuum-front speeds
        ``v_L + 2 c_L/(gamma-1)`` and ``v_R - 2 c_R/(gamma-1)`` (there is no contact).

    Raises
    ------
    ValueError
        For a non-positive density or pressure (named) or ``gamma <= 1``.

    References
    ----------
    E. F. Toro, Riemann Solvers and Numerical Methods for Fluid Dynamics,
    3rd ed., Springer (2009), ch. 4.
    """
    p, v = _solve(_state(left, "left"), _state(right, "right"), _gamma(gamma))
    return float(p), float(v)


# ----------------------------------------------------------------------------
# waves and sampling
# ----------------------------------------------------------------------------
def _waves(left, right, g):
    """Star state and wave speeds of both sides (Toro sect. 4.4, 4.6)."""
    rl, vl, pl = left
    rr, vr, pr = right
    cl, cr = _sound(rl, pl, g), _sound(rr, pr, g)
    p, v = _solve(left, right, g)
    gm = (g - 1.0) / (g + 1.0)
    w = {"p": p, "v": v, "cl": cl, "cr": cr, "vacuum": _vacuum(cl, vl, cr, vr, g)}
    if w["vacuum"]:
        w.update(left_head=vl - cl, left_tail=vl + 2.0 * cl / (g - 1.0),
                 right_tail=vr - 2.0 * cr / (g - 1.0), right_head=vr + cr)
        return w
    for side, (rk, vk, pk, ck, sgn) in (("left", (rl, vl, pl, cl, -1.0)),
                                        ("right", (rr, vr, pr, cr, 1.0))):
        r = p / pk
        if p > pk:  # shock: density from Rankine-Hugoniot, speed S_K
            w[side + "_rho"] = rk * (r + gm) / (gm * r + 1.0)
            w[side + "_shock"] = vk + sgn * ck * math.sqrt(
                (g + 1.0) / (2.0 * g) * r + (g - 1.0) / (2.0 * g))
        else:  # rarefaction: isentropic density, head and tail speeds
            w[side + "_rho"] = rk * r ** (1.0 / g)
            w[side + "_head"] = vk + sgn * ck
            w[side + "_tail"] = v + sgn * ck * r ** ((g - 1.0) / (2.0 * g))
    return w


def wave_speeds(left, right, gamma):
    """Speeds of the waves of the exact Riemann solution, ordered left to right.

    Shock speeds ``S_K = v_K -/+ c_K sqrt((gamma+1)/(2 gamma) p*/p_K + (gamma-1)/(2 gamma))``,
    rarefaction heads ``v_K -/+ c_K`` and tails ``v* -/+ c*_K`` (Toro 2009 sect. 4.4),
    the contact ``v*``; with vacuum generation (eq. 4.40 violated) the fan tails are
    the vacuum fronts ``v_L + 2 c_L/(gamma-1)`` and ``v_R - 2 c_R/(gamma-1)`` (sect. 4.6).

    Parameters
    ----------
    left, right : tuple of float
        ``(rho, v, p)`` states.
    gamma : float
        Ratio of specific heats, > 1.

    Returns
    -------
    dict of str to float
        Keys in left-to-right order, only those present: ``left_shock`` or
        ``left_head`` and ``left_tail``; ``contact`` (absent for vacuum); ``right_shock``
        or ``right_tail`` and ``right_head``. A wave at ``x = x0 + speed * t``.

    Examples
    --------
    >>> s = wave_speeds((1.0, 0.0, 1.0), (0.125, 0.0, 0.1), 1.4)
    >>> list(s)
    ['left_head', 'left_tail', 'contact', 'right_shock']
    """
    w = _waves(_state(left, "left"), _state(right, "right"), _gamma(gamma))
    keys = ("left_shock", "left_head", "left_tail", "contact",
            "right_shock", "right_tail", "right_head")
    w["contact"] = None if w["vacuum"] else w["v"]
    return {k: float(w[k]) for k in keys if w.get(k) is not None}


def sample(left, right, gamma, x, t, x0=0.0):
    """Exact solution of the Riemann problem at positions ``x`` and time ``t``.

    Samples the self-similar solution at ``S = (x - x0)/t`` following Toro (2009)
    sect. 4.5 (shocks, contact, rarefaction fans, e.g. the left fan
    ``rho = rho_L [2/(gamma+1) + (gamma-1)/((gamma+1) c_L) (v_L - S)]^(2/(gamma-1))``,
    ``v = 2/(gamma+1) [c_L + (gamma-1)/2 v_L + S]``) and sect. 4.6 for vacuum
    generation. Vectorised over ``x``.

    Parameters
    ----------
    left, right : tuple of float
        ``(rho, v, p)`` for ``x < x0`` and ``x > x0`` at ``t = 0``.
    gamma : float
        Ratio of specific heats, > 1.
    x : array_like
        Positions, any shape.
    t : float
        Time, >= 0. At ``t = 0`` the initial states are returned (``x < x0`` left,
        ``x >= x0`` right).
    x0 : float, optional
        Position of the initial discontinuity.

    Returns
    -------
    dict
        ``rho``, ``v``, ``p``: float64 arrays shaped like ``x``. In a vacuum region
        ``rho = p = 0`` and ``v = S`` (the free-streaming speed, continuous with
        both fans at the vacuum fronts).

    Raises
    ------
    ValueError
        For invalid states or ``gamma`` (named), negative or non-finite ``t``,
        or non-finite ``x``.

    Examples
    --------
    >>> import numpy as np
    >>> s = sample((1.0, 0.0, 1.0), (0.125, 0.0, 0.1), 1.4, np.array([-0.5, 0.5]), 0.2)
    >>> np.round(s["rho"], 4)
    array([1.   , 0.125])
    """
    g = _gamma(gamma)
    L, R = _state(left, "left"), _state(right, "right")
    x = np.asarray(x, dtype=np.float64)
    t = float(t)
    if not (np.isfinite(t) and t >= 0.0):
        raise ValueError(f"time t={t!r} must be finite and >= 0")
    if not np.all(np.isfinite(x)):
        raise ValueError("positions x contain NaN or inf; pass finite positions")
    rho, v, p = (np.empty(x.shape) for _ in range(3))

    def put(mask, state):
        rho[mask], v[mask], p[mask] = state

    if t == 0.0:
        put(x < x0, L)
        put(x >= x0, R)
        return {"rho": rho, "v": v, "p": p}

    S = (x - x0) / t
    w = _waves(L, R, g)
    gp = 2.0 / (g + 1.0)
    todo = np.ones(x.shape, dtype=bool)  # points not yet assigned
    for side, (rk, vk, pk), ck, sgn in (("left", L, w["cl"], -1.0),
                                        ("right", R, w["cr"], 1.0)):
        d = sgn * S  # mirror so that "outward" is d increasing on both sides
        if side + "_shock" in w:
            out = d >= sgn * w[side + "_shock"]
            put(out, (rk, vk, pk))
            put(~out & (d > sgn * w["v"]), (w[side + "_rho"], w["v"], w["p"]))
            todo &= d <= sgn * w["v"]
            continue
        out = d >= sgn * w[side + "_head"]
        put(out, (rk, vk, pk))
        fan = ~out & (d > sgn * w[side + "_tail"])
        bracket = gp - sgn * (g - 1.0) / ((g + 1.0) * ck) * (vk - S[fan])
        rho[fan] = rk * bracket ** (2.0 / (g - 1.0))
        v[fan] = gp * (-sgn * ck + 0.5 * (g - 1.0) * vk + S[fan])
        p[fan] = pk * bracket ** (2.0 * g / (g - 1.0))
        todo &= d <= sgn * w[side + "_tail"]
        if not w["vacuum"]:
            put(~out & ~fan & (d > sgn * w["v"]), (w[side + "_rho"], w["v"], w["p"]))
            todo &= d <= sgn * w["v"]
    if w["vacuum"]:  # between the two vacuum fronts
        rho[todo], v[todo], p[todo] = 0.0, S[todo], 0.0
    else:  # only points exactly on the contact remain: take the left star state
        put(todo, (w["left_rho"], w["v"], w["p"]))
    return {"rho": rho, "v": v, "p": p}
