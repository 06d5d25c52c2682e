"""The (Z, y) SPH family as small scheme objects over one engine.

A scheme says only how the volume-element weight Z_i is obtained and how y_i follows
(Saitoh & Makino 2013, ApJ 768, 44, sec. 2; talk eqs. 4-12); the engine
(:mod:`meshless.hydro.integrate`) owns the loops and the kernel in
:mod:`meshless.hydro.sph.volume_element` computes forces and heating from (Z, y, p).

======== ========================================================= =====================
name     Z_i, y_i                                                   source
======== ========================================================= =====================
ssph     Z = m, y = rho = sum m_j W_ij                             Springel & Hernquist 2002
ssph-ac  ssph + artificial conductivity on u                       Price 2008
disph    Z = (gamma-1) m u, y = p = sum Z_j W_ij                   Saitoh & Makino 2013 eq. 4-5
ydisph   y = p^alpha, Z = y V, y_i = sum Z_j W_ij by relaxation    talk eqs. 6-8
ve       Z = V evolved by talk eq. 11, y = 1 (sum V_j W_ij = 1)    talk eqs. 9-12
spsph    Z constant, y evolved by continuity + diffusion           Yamamoto et al. 2015
======== ========================================================= =====================

Hooks: ``setup(sim)`` (initial per-scheme fields), ``volume(sim, x, v, u, V)`` -> dict with Z, y,
g (grad-h factor), div, curl and diagnostics; flags ``conductivity`` (alpha_u of the Price 2008
term) and ``evolves_volume`` (V is a state variable integrated by the leapfrog).
"""
from __future__ import annotations

import numpy as np

from meshless.errors import Breakdown, ConvergenceError, check_maxiter, warn_convergence
from meshless.hydro.scheme import Scheme, register
from meshless.hydro.sph.volume_element import forces, implicit_volume


class ZYScheme(Scheme):
    """The (Z, y) family's base: Z = m (standard SPH) unless a subclass overrides
    :meth:`weights` or :meth:`volume`; forces and heating from the one kernel of
    :mod:`meshless.hydro.sph.volume_element`."""

    name = "zy"

    def weights(self, sim, u):
        return sim.state.m

    def volume(self, sim, x, v, u, V):
        """The density-loop hook: Z, y = sum Z_j W_ij, grad-h g, div v, |curl v| (None when the
        viscosity has no switch that reads them: the pass is then ~25% cheaper)."""
        Z = self.weights(sim, u)
        s = sim.sums(x, v, Z, want_div=sim.av.needs_div)
        return dict(Z=Z, y=s["y"], g=sim.grad_h(s), div=s["div"], curl=s["curl"])

    def evaluate(self, sim, x, v, u, V, alpha, t):
        """Forces and heating of the (Z, y) kernel (:func:`meshless.hydro.sph.volume_element.forces`)."""
        return self._zy_evaluate(sim, x, v, u, V, alpha, t)

    def _zy_evaluate(self, sim, x, v, u, V, alpha, t, alpha_y=0.0):
        info = self.volume(sim, x, v, u, V)
        Z, y, g = info.pop("Z"), info.pop("y"), info.pop("g")
        div, curl = info.pop("div"), info.pop("curl")
        if np.any(~(Z > 0)) or np.any(~(y > 0)):
            i = int(np.flatnonzero(~((Z > 0) & (y > 0)))[0])
            raise Breakdown(f"scheme {self.name}: particle {i} has Z={Z[i]!r}, y={y[i]!r} "
                            f"at t={t!r}; volumes must be positive", t=t, particle=i,
                            quantity="Z/y", value=float(Z[i] if not Z[i] > 0 else y[i]))
        st = sim.state
        m = st.m
        rho = m * y / Z
        P = sim.eos.pressure(rho, u)
        c = sim.eos.sound_speed(rho, u)
        alpha_eff = sim.av.effective_alpha(alpha, div, curl, c, st.H)
        rho_av = sim._sums["ym"] if sim.av.density == "mass" else rho
        dY = np.empty(st.n) if alpha_y > 0 else None
        F, dU, dV, vsig, dyt = forces(x, v, m, u, st.H, Z, sim.Zt, g, y, P, rho_av, c, alpha_eff,
                                      sim.pairs, sim.box, sim.kid, beta=sim.av.beta,
                                      alpha_u=self.conductivity, alpha_y=alpha_y, dY=dY,
                                      dw=sim._sums.get("dw"))
        out = dict(F=F, dU=dU, rho=rho, P=P, c=c, vsig=vsig, Z=Z, y=y, dV=dV, dyt=dyt,
                   div=div, curl=curl, info=info)
        if dY is not None:
            out["dY"] = dY
        if not self.evolves_volume:
            out["V"] = Z / y
        return out

    def output(self, sim):
        """Z, y, rho (and V unless evolved) at the current x, u, from the density hook."""
        st = sim.state
        info = self.volume(sim, st.x, st.v, st.u, st.V)
        Z, y = info["Z"], info["y"]
        out = {"Z": Z, "y": y, "rho": st.m * y / Z}
        if not self.evolves_volume:
            out["V"] = Z / y
        return out


@register
class SSPH(ZYScheme):
    """Standard density-energy SPH with grad-h terms (Springel & Hernquist 2002 sec. 2)."""

    name = "ssph"


@register
class SSPHAC(ZYScheme):
    """SSPH plus Price (2008, J. Comput. Phys. 227, 10040) artificial conductivity on u.

    ``alpha_u`` (default 1) scales du_i/dt += sum_j m_j (alpha_u/2) v^u_sig (u_i - u_j)/rho_ij
    r^_ij . gradbar W_ij with v^u_sig = sqrt(|p_i - p_j| / rho_ij).
    """

    name = "ssph-ac"
    defaults = {"alpha_u": 1.0}

    def __init__(self, **params):
        super().__init__(**params)
        self.conductivity = float(self.params["alpha_u"])
        if not self.conductivity >= 0:
            raise ValueError(f"alpha_u={self.conductivity!r} must be >= 0")


@register
class DISPH(ZYScheme):
    """Density-independent SPH: Z = (gamma - 1) m u, y = p (Saitoh & Makino 2013 eq. 4-5, talk eq. 5)."""

    name = "disph"

    def weights(self, sim, u):
        return (sim.gamma - 1.0) * sim.state.m * u      # = (p + pressure_shift) V


def _relaxation_unconverged(sim, kmax, res, tol, prev=None):
    """ydisph's relaxation ended at max_iter above tol: a ConvergenceWarning naming the residual
    and the step (once per run, :func:`meshless.errors.warn_convergence`).  When it does not
    contract -- its last change ``res`` not below the one before, ``prev`` -- it diverges or
    oscillates and p is wrong, not merely inexact: a ConvergenceError.  (The size of the last
    change is no hard threshold: from the warm start the first change is O(1) and the iteration
    still converges.)"""
    where = f"step {sim.steps} (t={sim.t:.6g})"
    if prev is not None and not res < prev:
        raise ConvergenceError(f"ydisph relaxation does not contract: its last change of Z went "
                               f"from {prev:.3g} to {res:.3g} at max_iter={kmax}, {where}; use "
                               "relax < 1 (under-relaxation) or a larger alpha",
                               t=sim.t, quantity="residual", value=float(res))
    warn_convergence(sim, "ydisph relaxation",
                     f"ydisph relaxation stopped at max_iter={kmax} with residual {{res:.3g}} > "
                     f"tol={tol:g} at {{first}} ({{count}} evaluation(s) so far, worst residual "
                     "{worst:.3g}); raise max_iter or use relax < 1", float(res), where,
                     stacklevel=5)


@register
class YDISPH(ZYScheme):
    """y = p^alpha, Z = y V with y_i = sum_j Z_j W_ij solved by under-relaxation (talk eqs. 6-8).

    With E_i = (gamma - 1) m_i u_i and V^k = Z^k / y^k, y^k = sum_j Z^k_j W_ij:
    Z^{k+1} = (1 - w) Z^k + w p(V^k)^alpha V^k,  p(V) = E / V, i.e.
    Z^{k+1} = (1 - w) Z^k + w E^alpha (V^k)^(1 - alpha).  The fixed point is
    Z = E y^(1 - 1/alpha), p = E y / Z = y^(1/alpha).  Iteration stops when
    max_i |Z^{k+1} - Z^k| / Z^k < tol; the engine then uses (Z^k, y^k), so y is exactly the sum of
    the Z it is used with (one extra full pass gives the grad-h sums) and the energy identity holds for that iterate.  Warm start:
    Z^0 = E (Z/E of the previous step).  alpha = 1 gives Z = E: DISPH, bitwise.

    Parameters: ``alpha`` (default 0.5: the largest alpha of the measured grid 1, 0.7, 0.5, ...,
    0.05 whose Toro test 3 has no density above 1.5x the exact maximum at 4, 5, 8 and 10
    neighbours, docs/hydro.md "Strong shocks"; None -> 1/gamma, Hopkins 2013 pressure-entropy), ``relax``
    (w, default 1), ``tol`` (1e-10), ``max_iter`` (500).  Linearised, a mode with kernel
    response kappa shrinks by 1 - w (alpha + kappa (1 - alpha)) per iteration: alpha -> 0
    approaches the implicit volume element and the iteration count measures its conditioning.
    """

    name = "ydisph"
    defaults = {"alpha": 0.5, "relax": 1.0, "tol": 1e-10, "max_iter": 500}

    def setup(self, sim):
        a = self.params["alpha"]
        self.alpha = 1.0 / sim.gamma if a is None else float(a)
        if not 0.0 < self.alpha <= 1.0:
            raise ValueError(f"ydisph alpha={self.alpha!r} must be in (0, 1] (1 = disph)")
        w = float(self.params["relax"])
        if not 0.0 < w <= 1.0:
            raise ValueError(f"ydisph relax={w!r} must be in (0, 1]")
        check_maxiter(self.params["max_iter"], "ydisph max_iter")
        if not 0.0 < float(self.params["tol"]) < 1.0:
            raise ValueError(f"ydisph tol={self.params['tol']!r} must be in (0, 1), e.g. 1e-10")
        if "ydisph_ratio" not in sim.state.extra:
            sim.state.extra["ydisph_ratio"] = np.ones(sim.state.n)

    def volume(self, sim, x, v, u, V):
        E = (sim.gamma - 1.0) * sim.state.m * u
        a, w = self.alpha, float(self.params["relax"])
        tol, kmax = float(self.params["tol"]), int(self.params["max_iter"])
        Z = E * sim.state.extra["ydisph_ratio"]
        res = prev = np.inf
        for k in range(1, kmax + 1):
            prev = res
            y = sim.sums(x, v, Z, want_div="y")["y"]
            if a == 1.0:
                Zn = (1.0 - w) * Z + w * E
            else:
                Zn = (1.0 - w) * Z + w * E ** a * (Z / y) ** (1.0 - a)
            res = float(np.max(np.abs(Zn - Z) / Z))
            if not np.isfinite(res):
                raise Breakdown("ydisph relaxation produced a non-finite Z (iteration "
                                f"{k}); u or y is not positive somewhere", quantity="Z")
            if res < tol:
                break
            Z = Zn
        else:
            _relaxation_unconverged(sim, kmax, res, tol, prev if kmax > 1 else None)
        # the full pass (grad-h sums, div v) with the Z used: y here equals the last y^k bitwise
        s = sim.sums(x, v, Z, want_div=sim.av.needs_div)
        sim.state.extra["ydisph_ratio"] = Z / E
        return dict(Z=Z, y=s["y"], g=sim.grad_h(s), div=s["div"], curl=s["curl"],
                    iterations=k, residual=res)


@register
class VE(ZYScheme):
    """Volume-element SPH: Z = V with sum_j V_j W_ij = 1, V evolved explicitly (talk eqs. 9-12).

    The engine uses Z = V (a state variable), y = 1 and no grad-h term, so the force is talk
    eq. (10) generalised to per-particle H, m_i du_i/dt = p_i V_i sum_j V_j v_ij.grad W_ij(H_i),
    and dV_i/dt = -V_i sum_j V_j v_ij . grad W_ij(H_i) (eq. 11), which is exactly
    -(m_i/p_i) du_i/dt: the first law holds particle by particle, total energy is conserved
    exactly by the semi-discrete system, and sum_j V_j W_ij = 1 is NOT enforced: its drift
    max_i |sum_j V_j W_ij - 1| is logged as ``constraint``.

    Parameters: ``v_init`` = "shepard" (V_i = 1 / sum_j W_ij, default), "sph" (m_i / rho_i) or
    "solve" (K V = 1 by scipy.sparse; fails loudly when it yields V <= 0).
    """

    name = "ve"
    evolves_volume = True
    defaults = {"v_init": "shepard"}

    def setup(self, sim):
        st = sim.state
        if sim.restarted:
            return
        how = self.params["v_init"]
        if how == "solve":
            sol = implicit_volume(st.x, st.H, box=sim.box, kernel=sim.kernel_name)
            if sol.negative:
                raise ValueError(f"ve v_init='solve': K V = 1 gave {sol.negative} volumes <= 0 "
                                 f"(cond(K) = {sol.cond:.3g}); the implicit volume element is "
                                 "ill-conditioned here, use v_init='shepard'")
            st.V = sol.V
        elif how in ("shepard", "sph"):
            Z = np.ones(st.n) if how == "shepard" else st.m
            s = sim.sums(st.x, st.v, Z, want_div=False)
            st.V = Z / s["y"]
        else:
            raise ValueError(f"ve v_init={how!r}: choose 'shepard', 'sph' or 'solve'")

    def volume(self, sim, x, v, u, V):
        s = sim.sums(x, v, V, want_div=sim.av.needs_div)
        n = V.size
        return dict(Z=V, y=np.ones(n), g=np.zeros(n), div=s["div"], curl=s["curl"],
                    constraint=float(np.max(np.abs(s["y"] - 1.0))))

@register
class SPSPH(ZYScheme):
    """Smoothed pseudo-density SPH (Yamamoto, Saitoh & Makino 2015, PASJ 67; talk "Pseudo-Density
    formulation"): a dummy weight Z_i, constant per particle like a mass, and its pseudo-density
    y_i, a state variable evolved like a mass density plus an artificial diffusion that keeps it
    smooth across a contact; V_i = Z_i / y_i enters the same (Z, y) kernel as every scheme
    (docs/methods/spsph.md).

        dy_i/dt = sum_j Z_j v_ij . grad W_ij(H_i) + D_i,                           (C), (D)

    D_i the pseudo-density diffusion of :func:`meshless.hydro.sph.volume_element.forces`,
    (alpha_y/2) v_sig,ij Z_j (y_i - y_j)/ybar_ij r^_ij . gradbar W_ij.  Forces and heating are
    the (Z, y) kernel with f_ij = 1 (y is not a kernel sum: no grad-h term), so
    m_i du_i/dt = -p_i dV_i/dt|_C (the first law for the continuity part); D moves volume
    between neighbours without work, and u is never diffused.  Total energy is conserved exactly
    by the semi-discrete system (the identity of docs/hydro.md holds for any y) and to O(dt^2)
    by the KDK leapfrog; momentum to round-off by pair antisymmetry.

    Parameters
    ----------
    z : "volume" (default) or "pV"
        Z_i = m_i / rho_i^0, rho^0 the problem's nominal density (``problem.rho``; else the SPH
        density sum), so y starts at 1 and never depends on p; or Z_i = (gamma - 1) m_i u_i^0 =
        (p_i^0 + pressure_shift) V_i^0 (the DISPH weight at t = 0), so y starts at p: 2.7x
        better on Sod, but Z then varies like u (1e5 at Toro's test 3) and the strong shock
        fails as DISPH does (docs/methods/spsph.md).
    alpha_y : float
        Diffusion coefficient of y (chosen by measurement: docs/methods/spsph.md).
    y_init : "auto" (default), "exact" or "sum"
        y_i(0) = Z_i rho_i^0 / m_i, so V_i(0) = m_i / rho_i^0 exactly and y is as smooth as Z
        makes it ("exact"; "auto" when the problem gives its nominal density), or
        y_i(0) = sum_j Z_j W_ij(H_i) ("sum", which carries the kernel's density error at a
        contact or a free surface into the initial state).
    """

    name = "spsph"
    evolved = ("spsph_y",)
    defaults = {"z": "volume", "alpha_y": 1.0, "y_init": "auto"}

    def __init__(self, **params):
        super().__init__(**params)
        if self.params["z"] not in ("volume", "pV"):
            raise ValueError(f"spsph z={self.params['z']!r}: choose 'volume' (Z = initial "
                             "volume, y ~ 1) or 'pV' (Z = (gamma-1) m u at t = 0, y ~ p)")
        a = float(self.params["alpha_y"])
        if not (np.isfinite(a) and a >= 0):
            raise ValueError(f"spsph alpha_y={a!r} must be finite and >= 0 (0: no diffusion)")
        self.alpha_y = a
        if self.params["y_init"] not in ("auto", "sum", "exact"):
            raise ValueError(f"spsph y_init={self.params['y_init']!r}: choose 'auto', 'sum' or "
                             "'exact'")

    def setup(self, sim):
        st = sim.state
        if sim.restarted:
            return
        nominal = getattr(sim.problem, "rho", None)
        how = self.params["y_init"]
        if how == "auto":
            how = "sum" if nominal is None else "exact"
        if how == "exact" and nominal is None:
            raise ValueError("spsph y_init='exact' needs the problem's nominal density "
                             "(problem.rho); use y_init='sum'")
        rho0 = sim.sums(st.x, st.v, st.m, want_div=False)["y"] if nominal is None else nominal
        rho0 = np.broadcast_to(np.asarray(rho0, dtype=float), (st.n,))
        Z = st.m / rho0 if self.params["z"] == "volume" else (sim.gamma - 1.0) * st.m * st.u
        st.extra["spsph_Z"] = np.array(Z)
        if how == "exact":       # y = Z rho0 / m: V = m / rho0 exactly, y smooth by construction
            st.extra["spsph_y"] = Z * rho0 / st.m
        else:                    # the kernel sum of the weights (carries the SPH density error)
            st.extra["spsph_y"] = sim.sums(st.x, st.v, Z, want_div=False)["y"]
        st.extra["spsph_y_rate"] = np.zeros(st.n)

    def volume(self, sim, x, v, u, V):
        Z = sim.state.extra["spsph_Z"]         # constant per particle, like a mass
        s = sim.sums(x, v, Z, want_div=sim.av.needs_div)
        return dict(Z=Z, y=sim.field("spsph_y"), g=np.zeros(Z.size), div=s["div"],
                    curl=s["curl"])

    def evaluate(self, sim, x, v, u, V, alpha, t):
        out = self._zy_evaluate(sim, x, v, u, V, alpha, t, alpha_y=self.alpha_y)
        Z, y = out["Z"], out["y"]
        rate = -out["dV"] * y * y / Z              # (C): the kernel's dV = -(Z/y^2) (C)
        if "dY" in out:
            rate = rate + out.pop("dY")           # (D)
        out["rates"] = {"spsph_y": rate}
        return out
