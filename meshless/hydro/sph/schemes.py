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

Hooks (:class:`ZYScheme`): ``zmode`` and the compiled weight hook ``zkind`` (how Z and y are
obtained, :mod:`meshless.hydro.sph.flavour`), ``setup(sim)`` (initial per-scheme fields), flags
``conductivity`` (alpha_u of the Price 2008 term), ``alpha_y`` (the pseudo-density diffusion)
and ``evolves_volume`` (V is a state variable integrated by the leapfrog).
"""
from __future__ import annotations

import numpy as np

from meshless.errors import Breakdown, ConvergenceError, ConvergenceWarning, check_maxiter
from meshless.hydro.scheme import Evaluation, Scheme, register
from meshless.hydro.sph import flavour
from meshless.hydro.sph.flavour import Z_GIVEN, Z_HOOK, Z_PSEUDO, Z_RELAX, Z_VOLUME
from meshless.hydro.sph.volume_element import implicit_volume
from meshless.hydro.stages import BAD_Z, BAD_ZY


class ZYScheme(Scheme):
    """The (Z, y) family's base: a weight Z_i and a way to get y_i (:mod:`meshless.hydro.sph.flavour`).

    A member says how Z is obtained, as compiled hooks the engine calls in both its Python
    step and its compiled step loop:

    ``zmode``
        ``Z_HOOK`` (Z_i from the weight hook, y = sum_j Z_j W_ij; the default), ``Z_RELAX``
        (ydisph: the hook gives E_i, Z by under-relaxation), ``Z_VOLUME`` (ve: Z = the evolved
        V, y = 1), ``Z_PSEUDO`` (spsph: Z constant, y evolved);
    ``zkind``
        the weight hook :func:`~meshless.hydro.sph.flavour.weight`: ``Z_MASS`` (Z = m, standard
        SPH; the default), ``Z_THERMAL`` (Z = prm[0] m u: DISPH with prm[0] = gamma - 1),
        ``Z_POWER`` (Z = prm[0] m^prm[1] u^prm[2]); ``z_params(sim)`` returns ``prm``;
    ``conductivity``, ``alpha_y``
        the Price 2008 conductivity on u and the pseudo-density diffusion on y.

    A subclass that overrides the Python :meth:`weights` instead (Z from numpy) still runs,
    through the Python step only (``zmode`` becomes ``Z_GIVEN``).
    """

    name = "zy"
    claims = frozenset({"momentum", "mass", "energy", "energy_identity", "uniform", "galilean", "restart", "errors"})
    compiled = True
    zmode = Z_HOOK
    zkind = flavour.Z_MASS
    alpha_y = 0.0

    def __init__(self, **params):
        super().__init__(**params)
        if type(self).weights is not ZYScheme.weights:
            self.zmode = Z_GIVEN

    def z_params(self, sim):
        """The ``prm`` array of the weight hook (:attr:`zkind`)."""
        return np.zeros(1)

    def relax_params(self):
        """(alpha, w, tol, max_iter, sigma) of the ``Z_RELAX`` relaxation (unused otherwise)."""
        return np.zeros(5)

    def weights(self, sim, u):
        """Z_i of every particle at the internal energies ``u`` (by the weight hook :attr:`zkind`)."""
        m = sim.state.m
        Z = np.empty(m.shape[0])
        flavour.weights(int(self.zkind), np.ascontiguousarray(self.z_params(sim), dtype=float), m,
                        np.ascontiguousarray(u, dtype=float), Z)
        return Z

    # ---------------------------------------------------------------- the compiled hooks
    def config(self, sim) -> flavour.ZYConfig:
        """The settings of the compiled passes (:data:`~meshless.hydro.sph.flavour.ZYConfig`)."""
        av = sim.av
        return flavour.ZYConfig(
            int(self.zkind), np.ascontiguousarray(self.z_params(sim), dtype=float),
            int(self.zmode), int(sim.kid),
            2 if av.needs_div else 1, int(sim.eos.kind), np.ascontiguousarray(sim.eos.params),
            float(av.beta), float(self.conductivity), float(self.alpha_y), bool(av.balsara),
            av.density == "mass", av.switch is not None, float(av.alpha_min),
            float(av.alpha_max), float(av.ell), np.ascontiguousarray(self.relax_params(), dtype=float))

    def inputs(self, sim, u, V):
        """The per-particle inputs of the compiled evaluation: (Z given, y given, warm-start
        ratio), arrays of the state (empty where the mode does not read them)."""
        none = np.empty(0)
        if self.zmode == Z_GIVEN:
            return (np.ascontiguousarray(self.weights(sim, u), dtype=float), none, none)
        if self.zmode == Z_VOLUME:
            return (np.ascontiguousarray(V, dtype=float), none, none)
        return (none, none, none)

    def compiled_hooks(self, sim):
        if type(self).evaluate is not ZYScheme.evaluate:
            return (f"scheme {self.name!r} overrides evaluate() in Python "
                    f"({type(self).__name__}.evaluate); the compiled step would bypass it")
        if self.zmode == Z_GIVEN:
            return (f"scheme {self.name!r} computes Z in Python ({type(self).__name__}.weights); "
                    "a compiled step needs a weight hook of meshless.hydro.sph.flavour (zkind "
                    "Z_MASS, Z_THERMAL or Z_POWER with z_params)")
        return flavour.evaluate, self.config(sim)

    def evaluate(self, sim, x, v, u, V, alpha, t):
        """Every rate at one state by the compiled evaluation (:func:`~meshless.hydro.sph.flavour.evaluate`)."""
        st = sim.state
        n, dim = x.shape
        w = flavour.work_arrays(n, dim)
        Zin, yin, ratio = self.inputs(sim, u, V)
        code, i = flavour.evaluate(self.config(sim), x, v, u, st.H, st.m, sim.Zt,
                                   (Zin, yin, ratio), np.ascontiguousarray(alpha, dtype=float),
                                   sim.pairs.compiled(stored=self.zmode == Z_RELAX), w)
        self.check(code, i, w, t, sim)
        msg = self.convergence_message(w.stats, sim)
        if msg:
            sim.warn(msg, category=ConvergenceWarning)
        return Evaluation(F=w.F, dU=w.dU, rho=w.rho, P=w.p, c=w.c, vsig=w.vsig, Z=w.Z, y=w.y,
                          V=None if self.evolves_volume else w.Z / w.y, dV=w.dV,
                          dalpha=w.dalpha, dH=w.dH, rates=self.rates(w),
                          div=w.divv if sim.av.needs_div else None,
                          curl=w.curl if sim.av.needs_div else None,
                          info=self.diagnostics(w.stats, sim))

    def rates(self, w):
        """{name: rate} of the ``evolved`` fields (none for the plain members)."""
        return None

    def diagnostics(self, stats, sim):
        """The per-step info of the evaluation's ``stats`` (none for the plain members)."""
        return {}

    def convergence_message(self, stats, sim):
        """A warning when the evaluation's iterative part stopped above its tolerance."""
        return None

    def check(self, code, i, w, t, sim):
        """Raise the :class:`~meshless.errors.Breakdown` a failed evaluation's status means."""
        if code == BAD_ZY:
            raise Breakdown(f"scheme {self.name}: particle {i} has Z={w.Z[i]!r}, y={w.y[i]!r} "
                            f"at t={t!r}; volumes must be positive", t=t, particle=i,
                            quantity="Z/y", value=float(w.Z[i] if not w.Z[i] > 0 else w.y[i]))
        if code == BAD_Z:
            raise Breakdown(f"{self.name} relaxation produced a non-finite Z (iteration "
                            f"{int(w.stats[0])}) at t={t!r}; u or y is not positive somewhere",
                            t=t, quantity="Z")

    def output(self, sim):
        """Z, y, rho (and V unless evolved) at the current x, u (the density stage alone)."""
        st = sim.state
        n, dim = st.x.shape
        w = flavour.work_arrays(n, dim)
        Zin, yin, ratio = self.inputs(sim, st.u, st.V)
        cfg = self.config(sim)
        pl = sim.pairs
        code, i = flavour.density_stage(cfg.zkind, cfg.zprm, cfg.zmode, st.x, st.v, st.u, st.H,
                                        st.m, sim.Zt, Zin, yin, ratio, cfg.relax, pl.indptr,
                                        pl.indices, pl.L, pl.per, cfg.kid, 1, w.Z, w.y, w.dy,
                                        w.yt, w.dyts, w.divv, w.curl, w.ym, np.empty(0), w.E,
                                        w.stats)
        self.check(code, i, w, sim.t, sim)
        Z, y = w.Z, w.y
        out = {"Z": Z, "y": y, "rho": st.m * y / Z}
        if not self.evolves_volume:
            out["V"] = Z / y
        return out


@register
class SSPH(ZYScheme):
    """Standard density-energy SPH with grad-h terms (Springel & Hernquist 2002 sec. 2)."""

    name = "ssph"
    claims = ZYScheme.claims | {"engines"}


@register
class SSPHAC(ZYScheme):
    """SSPH plus Price (2008, J. Comput. Phys. 227, 10040) artificial conductivity on u.

    ``alpha_u`` (default 1) scales du_i/dt += sum_j m_j (alpha_u/2) v^u_sig (u_i - u_j)/rho_ij
    r^_ij . gradbar W_ij with v^u_sig = sqrt(|p_i - p_j| / rho_ij).
    """

    name = "ssph-ac"
    claims = ZYScheme.claims | {"contact", "engines"}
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
    claims = ZYScheme.claims | {"contact", "engines"}
    zkind = flavour.Z_THERMAL        # Z = (gamma - 1) m u = (p + pressure_shift) V

    def z_params(self, sim):
        return np.array([sim.gamma - 1.0])


#: ydisph's relaxation contracts every mode by max(|1 - w alpha|, |1 - w|) per iteration or
#: less (module docstring of YDISPH: 1/3 at the defaults), so after RELAXATION_HARD_ITER iterations a last
#: change of Z still >= RELAXATION_HARD (100 %) means it does not converge: p is wrong
RELAXATION_HARD, RELAXATION_HARD_ITER = 1.0, 5


def _relaxation_unconverged(sim, kmax, res, tol):
    """ydisph's relaxation ended at max_iter above tol: a ConvergenceWarning naming the residual
    and the step, once per run (:func:`meshless.errors.warn_convergence`); a ConvergenceError
    when after at least :data:`RELAXATION_HARD_ITER` iterations the last change of Z is still
    :data:`RELAXATION_HARD` or more (it does not contract).  The size of the change alone is
    no threshold below that: from the DISPH start of step 0 the first change is O(1) (2.16 on
    Sod) and the iteration still converges."""
    where = f"step {sim.steps} (t={sim.t:.6g})"
    if kmax >= RELAXATION_HARD_ITER and not res < RELAXATION_HARD:
        raise ConvergenceError(f"ydisph relaxation does not converge: after max_iter={kmax} "
                               f"iterations the last change of Z is {res:.3g} >= "
                               f"{RELAXATION_HARD:g} at {where}; use relax < 1 "
                               "(under-relaxation) or a larger alpha",
                               t=sim.t, quantity="residual", value=float(res))
    sim.warn_convergence("ydisph relaxation",
                         f"ydisph relaxation stopped at max_iter={kmax} with residual "
                         f"{{res:.3g}} > tol={tol:g} at {{first}} ({{count}} report(s) so far, "
                         "worst residual {worst:.3g}); raise max_iter or use relax < 1",
                         float(res), where)


@register
class YDISPH(ZYScheme):
    """y = p^alpha, Z = y V with y_i = sum_j Z_j W_ij solved by under-relaxation (talk eqs. 6-8).

    With E_i = (gamma - 1) m_i u_i and V^k = Z^k / y^k, y^k = sum_j Z^k_j W_ij:
    Z^{k+1} = (1 - w) Z^k + w p(V^k)^alpha V^k,  p(V) = E / V, i.e.
    Z^{k+1} = (1 - w) Z^k + w E^alpha (V^k)^(1 - alpha).  The fixed point is
    Z = E y^(1 - 1/alpha), p = E y / Z = y^(1/alpha).  Iteration stops when
    max_i |Z^{k+1} - Z^k| / Z^k < tol; the engine then uses (Z^k, y^k), so y is exactly the sum of
    the Z it is used with (one extra full pass gives the grad-h sums) and the energy identity holds for that iterate.  Warm start
    (``warm``): "predict" (default) Z^0 = E^alpha H^(d (1 - alpha)) times the last
    evaluation's Z / (E^alpha H^(d (1 - alpha))), the local fixed point Z ~ E^alpha
    n^(alpha - 1) with the H solve's H^d n = const (:func:`~meshless.hydro.sph.flavour.warm_scale`;
    13-15% fewer passes than "last" on Sod, KH and Gresho, docs/hydro.md "What the warm start
    leaves"); "last": Z^0 = E (Z/E of the previous step).  alpha = 1 gives Z = E: DISPH, bitwise.

    Parameters: ``alpha`` (default 0.5: the largest alpha of the measured grid 1, 0.7, 0.5, ...,
    0.05 whose Toro test 3 has no density above 1.5x the exact maximum at 4, 5, 8 and 10
    neighbours, docs/hydro.md "Strong shocks"; None -> 1/gamma, Hopkins 2013 pressure-entropy), ``relax``
    (w; default None: 2 / (1 + alpha), see below), ``tol`` (1e-10, below), ``max_iter`` (500),
    ``chebyshev`` (True, below), ``warm`` ("predict", above).

    Linearised about the fixed point (in ln Z), a mode with kernel response kappa shrinks by
    1 - w s per iteration, s = alpha + kappa (1 - alpha).  The kernels' Fourier transforms are
    non-negative (B-splines: powers of sinc; Wendland: positive definite), so kappa is in
    [0, 1] and s in [alpha, 1]: the iteration converges for 0 < w < 2, and the w that minimises
    max |1 - w s| over that range (Richardson's optimal step for a spectrum in [alpha, 1]) is
    w = 2 / (1 + alpha), contracting by (1 - alpha) / (1 + alpha) per iteration instead of
    1 - alpha at w = 1 (alpha = 0.5: 1/3 against 1/2; docs/hydro.md "ydisph's relaxation").
    alpha -> 0 approaches the implicit volume element and the iteration count measures its
    conditioning.  alpha = 1 gives w = 1 and Z = E: DISPH, bitwise.

    ``chebyshev`` (default True, used with ``relax=None``): the Chebyshev semi-iteration
    over the same spectrum (Varga, Matrix Iterative Analysis, 1962, ch. 5): with Z_R^{k+1} the
    Richardson iterate above, Z^{k+1} = omega_{k+1} Z_R^{k+1} + (1 - omega_{k+1}) Z^{k-1},
    omega_1 = 1, omega_2 = 2 / (2 - sigma^2), omega_{k+1} = 4 / (4 - sigma^2 omega_k), with
    sigma = (1 - alpha) / (1 + alpha) the Richardson contraction; linearised, the error then
    shrinks by sigma / (1 + sqrt(1 - sigma^2)) per iteration (0.17 at alpha = 0.5, against
    1/3).  The stopping test is still the Richardson step max_i |Z_R^{k+1} - Z^k| / Z^k < tol
    and the fixed point is the same (measured: 22-30% fewer passes on Sod, KH and Gresho,
    docs/hydro.md "ydisph's relaxation"); an iterate that would not be positive takes the
    Richardson step.  alpha = 1 gives sigma = 0: plain, DISPH bitwise.

    ``tol`` = 1e-10: the total energy is conserved at any iterate (docs/hydro.md "Exact
    conservation"), so the tolerance only sets how closely y obeys y = p^alpha, and the error
    that matters is tol against the smallest relative perturbation a run resolves.  For shocks
    and vortices (>= 1e-3) tol = 1e-6 halves the passes and moves the measured errors by
    <= 4e-5 of themselves; the linear sound wave of relative amplitude 1e-6 needs 1e-8 or
    less (its 2D order 1.29 becomes 1.72 at 1e-6 with the plain relaxation and warm="last",
    1.52 with Chebyshev, 1.32 with the predicted start), hence the default (docs/hydro.md "The
    tolerance").
    """

    name = "ydisph"
    claims = ZYScheme.claims | {"contact", "engines"}
    defaults = {"alpha": 0.5, "relax": None, "tol": 1e-10, "max_iter": 500, "chebyshev": True,
                "warm": "predict"}
    zmode = Z_RELAX
    zkind = flavour.Z_THERMAL        # E = (gamma - 1) m u

    def z_params(self, sim):
        return np.array([sim.gamma - 1.0])

    def setup(self, sim):
        a = self.params["alpha"]
        self.alpha = 1.0 / sim.gamma if a is None else float(a)
        if not 0.0 < self.alpha <= 1.0:
            raise ValueError(f"ydisph alpha={self.alpha!r} must be in (0, 1] (1 = disph)")
        w = self.params["relax"]
        try:
            self.relax = 2.0 / (1.0 + self.alpha) if w is None else float(w)
        except (TypeError, ValueError):
            self.relax = float("nan")
        if not 0.0 < self.relax < 2.0:
            raise ValueError(f"ydisph relax={w!r} must be in (0, 2) (None: the optimal "
                             f"2 / (1 + alpha) = {2.0 / (1.0 + self.alpha):.4g})")
        cheb = self.params["chebyshev"]
        if not isinstance(cheb, (bool, np.bool_)):
            raise ValueError(f"ydisph chebyshev={cheb!r} must be True or False")
        # Chebyshev semi-iteration needs the optimal step's spectrum bound: with relax=None
        self.sigma = (1.0 - self.alpha) / (1.0 + self.alpha) if (cheb and w is None) else 0.0
        check_maxiter(self.params["max_iter"], "ydisph max_iter")
        if not 0.0 < float(self.params["tol"]) < 1.0:
            raise ValueError(f"ydisph tol={self.params['tol']!r} must be in (0, 1), e.g. 1e-10")
        warm = self.params["warm"]
        if warm not in ("predict", "last"):
            raise ValueError(f"ydisph warm={warm!r} must be 'predict' (the local fixed point, "
                             "the default) or 'last' (Z/E of the last evaluation)")
        # the warm start's carried factor c (flavour.density_stage; 0: none yet, Z^0 = E).
        # A checkpoint of an older version holds Z/E under "ydisph_ratio": start cold from it
        ex = sim.state.extra
        ex.pop("ydisph_ratio", None)
        if "ydisph_warm" not in ex or np.shape(ex["ydisph_warm"]) != (sim.state.n,):
            ex["ydisph_warm"] = np.zeros(sim.state.n)
        else:
            ex["ydisph_warm"] = np.ascontiguousarray(ex["ydisph_warm"], dtype=float)

    def relax_params(self):
        # the warm start Z^0 = c E^pE H^(qH d) (flavour.warm_scale)
        pE, qH = (self.alpha, 1.0 - self.alpha) if self.params["warm"] == "predict" else (1.0, 0.0)
        return np.array([self.alpha, self.relax, float(self.params["tol"]),
                         float(int(self.params["max_iter"])), self.sigma, pE, qH])

    def inputs(self, sim, u, V):
        none = np.empty(0)
        return (none, none, sim.state.extra["ydisph_warm"])

    def diagnostics(self, stats, sim):
        return {"iterations": int(stats[0]), "residual": float(stats[1])}

    def convergence_message(self, stats, sim):
        """The relaxation stopped at max_iter above tol (``stats[3]``): one
        :class:`~meshless.errors.ConvergenceWarning` per run naming the residual and the step,
        its line in ``info["warnings"]`` kept up to date (:func:`_relaxation_unconverged`);
        returns None, so the engine adds no per-step copy."""
        if stats[3] > 0:
            _relaxation_unconverged(sim, int(self.params["max_iter"]), float(stats[1]),
                                    float(self.params["tol"]))
        return None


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
    claims = ZYScheme.claims | {"engines"}
    evolves_volume = True
    zmode = Z_VOLUME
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

    def diagnostics(self, stats, sim):
        return {"constraint": float(stats[2])}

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
    claims = ZYScheme.claims | {"contact", "engines"}
    evolved = ("spsph_y",)
    zmode = Z_PSEUDO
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

    def inputs(self, sim, u, V):
        return (sim.state.extra["spsph_Z"], np.ascontiguousarray(sim.field("spsph_y")),
                np.empty(0))

    def rates(self, w):
        return {"spsph_y": w.rate}
