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
           ("tests/test_timestep.py", "tests/test_steploop.py::"
            "test_pair_once_force_loop_is_the_per_row_loop_with_mass_defined_h"),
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
           "g = Ea[i] * (Z[i] / y[i]) ** (1.0 - a)",
           "g = Ea[i] * (Z[i] / y[i]) ** (1.0 + a)",
           ("tests/test_hydro_schemes.py",),
           "wrong exponent in the ydisph relaxation (wrong fixed point)"),
    Mutant("schemes-ydisph-warm-start-H-exponent", "meshless/hydro/sph/flavour.py",
           "    return E ** pE * H ** pH",
           "    return E ** pE * H ** -pH",
           ("tests/test_hydro_schemes.py::test_ydisph_warm_start_predictor",),
           "ydisph's predicted warm start scales with the wrong power of H (a worse start)"),
    Mutant("schemes-ydisph-stored-weights-self-pair", "meshless/hydro/sph/volume_element.py",
           "                sy += Z[indices[p]] * dwp[p]\n            y[i] = sig",
           "                sy += Z[indices[p]] * dwp[p] * (indices[p] != i)\n            y[i] = sig",
           ("tests/test_hydro_schemes.py::test_ydisph_relaxation_pass_from_stored_weights_is_bitwise",
            "tests/test_hydro_schemes.py::test_ydisph_warm_start_predictor"),
           "ydisph's cached relaxation pass drops the self term of y (a wrong fixed point)"),
    Mutant("schemes-ydisph-stored-derivative", "meshless/hydro/sph/volume_element.py",
           "                    if two:\n                        dwp[npairs + p] = dw\n",
           "                    if two:\n                        dwp[npairs + p] = dw * (1.0 + 1e-15)\n",
           ("tests/test_hydro_schemes.py::test_ydisph_relaxation_pass_from_stored_weights_is_bitwise",),
           "ydisph's last pass reads a kernel derivative one ulp off the evaluated one"),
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
           "        vals = [wn, -wn] + ([sf.qn[:, a]] if sf is not None else [])",
           "        vals = [wn, -0.5 * wn] + ([sf.qn[:, a]] if sf is not None else [])",
           ("tests/test_efg_hydro.py",),
           "efg's SCNI face integral not shared by the two cells of a face (sum_K b_IK != 0)"),
    # ---- issue 17 (round two): one each in code added since the last round, each caught by a
    # test of a property (docs/testing.md, "Mutants, round two")
    Mutant("r17-efg-mass-lumped-row-sum", "meshless/hydro/efg/mass.py",
           "self.ml = self.phiT @ self.m",
           "self.ml = self.phi @ self.m",
           ("tests/test_properties_17.py::test_mass_option_against_its_definition",),
           "efg mass='lumped' divides by the row sums of Phi (Phi m) instead of Phi^T m"),
    Mutant("efg-edge-viscosity-unequal-pair", "meshless/hydro/efg/edge_viscosity.py",
           "            FK[k, a] += -fa",
           "            FK[k, a] += -0.999 * fa",
           ("tests/test_efg_hydro.py::test_momentum_every_evaluation_and_over_a_run",),
           "the viscous face force is no longer equal and opposite (momentum)"),
    Mutant("efg-edge-viscosity-heat-one-side", "meshless/hydro/efg/edge_viscosity.py",
           "        HL[L[f]] += work",
           "        HL[L[f]] += 0.0 * work",
           ("tests/test_efg_hydro.py::test_semi_discrete_energy_rate_vanishes",),
           "the viscous work heats only the owner (energy identity)"),
    Mutant("efg-volume-gradient-centroid", "meshless/hydro/efg/volume_coupling.py",
           "    return np.ascontiguousarray(s * (d - cK)), np.ascontiguousarray(-s * cK)",
           "    return np.ascontiguousarray(s * (0.5 * d)), np.ascontiguousarray(-s * (0.5 * d))",
           ("tests/test_efg_volume_coupling.py::test_face_gradients_are_the_cell_volume_derivative",),
           "the cell-volume derivative taken at the generators' midpoint, not the face centroid"),
    Mutant("efg-volume-coupling-heat-dropped", "meshless/hydro/efg/scheme.py",
           '            dU = dU - ev["vq"] * efg_vcoup.volume_change(K, L, eKL, eLK, vb, n)',
           '            dU = dU - 0.0 * ev["vq"] * efg_vcoup.volume_change(K, L, eKL, eLK, vb, n)',
           ("tests/test_efg_volume_coupling.py::test_coupling_keeps_momentum_and_the_energy_identity",),
           "the work of the geometric-volume pressure not charged to u (energy identity)"),
    Mutant("efg-volume-q-rounded-reference", "meshless/hydro/efg/volume_coupling.py",
           "    return k * rho * c * c * (V * G0 - V0 * G) / (V0 * G)",
           "    return k * rho * c * c * (V - (V0 / G0) * G) / ((V0 / G0) * G)",
           ("tests/test_efg_volume_coupling.py::test_coupling_exerts_no_force_at_rest_and_keeps_a_moving_contact_exact",),
           "q from r G, which misses V0 in the last digit: a set at rest feels a round-off force"),
    Mutant("sparse-row-parallel-order", "meshless/sparse.py",
           "            for p in range(indptr[i], indptr[i + 1]):\n                s += data[p] * x[indices[p], c]",
           "            for p in range(indptr[i + 1] - 1, indptr[i] - 1, -1):\n                s += data[p] * x[indices[p], c]",
           ("tests/test_sparse.py",),
           "the general-k product sums a row backwards: the same value up to round-off, not scipy's bits"),
    Mutant("efg-ilu-transposed-permutation", "meshless/hydro/efg/mass.py",
           "            for i in range(n):\n                y[pc[i]] = b[i, c]",
           "            for i in range(n):\n                y[pr[i]] = b[i, c]",
           ("tests/test_properties_17.py::test_compiled_ilu_substitutions_are_superlus",),
           "the transposed ILU solve applies Pr where SuperLU's A^-T = Pr^T L^-T U^-T Pc^T has Pc^T"),
    Mutant("efg-ilu-refine-contraction-ignored", "meshless/hydro/efg/mass.py",
           "        active &= ~(rn <= goal) & ~slow",
           "        active &= ~(rn <= goal)",
           ("tests/test_properties_17.py::test_ilu_refinement_contracts_and_hands_a_stale_ilu_to_cg",),
           "a stale ILU is iterated on (to maxiter) instead of handed to CG"),
    Mutant("r17-efg-mass-projection-dropped", "meshless/hydro/efg/mass.py",
           "g -= self.m[:, None] * (g.sum(axis=0) / self.m.sum())",
           "g = g + 0.0",
           ("tests/test_properties_17.py::test_cg_projection_restores_momentum_of_an_inexact_solve",),
           "the momentum projection of efg's particle forces dropped (an inexact CG then leaks "
           "momentum)"),
    Mutant("r17-efg-mass-vbar-unweighted", "meshless/hydro/efg/mass.py",
           "vbar = (self.m @ v) / self.m.sum()",
           "vbar = v.mean(axis=0)",
           ("tests/test_properties_17.py::test_mass_option_against_its_definition",),
           "efg's Galilean split uses the unweighted mean velocity, not the mass-weighted one"),
    Mutant("r17-efg-rk2-half-energy-full-step", "meshless/hydro/efg/scheme.py",
           "uh = u0 + 0.5 * dt * dU1 / m",
           "uh = u0 + dt * dU1 / m",
           ("tests/test_properties_17.py::test_efg_rk2_half_state_is_second_order",),
           "efg's RK2 half state advances u by a full step"),
    Mutant("r17-efg-rk2-half-volume-stale", "meshless/hydro/efg/scheme.py",
           "Vh = V0 + 0.5 * dt * D1",
           "Vh = V0 + 0.0 * dt * D1",
           ("tests/test_properties_17.py::test_efg_rk2_half_state_is_second_order",),
           "efg's RK2 half state keeps the start volumes"),
    Mutant("r17-hllc-right-speed-no-shock-factor", "meshless/hydro/mfm/riemann.py",
           "sr = ur + cr * qr",
           "sr = ur + cr",
           ("tests/test_properties_17.py::test_hllc_star_and_wave_speeds_against_toro_equations",),
           "HLLC's right wave speed without the pressure-based shock factor q_R (Toro eq. 10.68)"),
    Mutant("r17-hllc-pvrs-factor", "meshless/hydro/mfm/riemann.py",
           "pe = 0.5 * (pl + pr) - 0.125 * (ur - ul) * (rl + rr) * (cl + cr)",
           "pe = 0.5 * (pl + pr) - 0.25 * (ur - ul) * (rl + rr) * (cl + cr)",
           ("tests/test_properties_17.py::test_hllc_against_toro_equations_on_random_states",),
           "PVRS pressure estimate with 1/4 instead of 1/8 (Toro eq. 9.20)"),
    Mutant("r17-kh-mcnally-decay-length", "meshless/problems/kh.py",
           "e2 = np.exp(np.minimum(0.25 - y, 0.0) / L)",
           "e2 = np.exp(np.minimum(0.25 - y, 0.0) / (2.0 * L))",
           ("tests/test_properties_17.py::test_kh_initial_state_is_mcnally_2012",),
           "McNally KH profile with a doubled decay length above the lower interface"),
    Mutant("r17-gresho-pressure-log", "meshless/problems/gresho.py",
           "mid = 9.0 + 12.5 * r * r - 20.0 * r + 4.0 * np.log(np.maximum(5.0 * rs, 1e-300))",
           "mid = 9.0 + 12.5 * r * r - 20.0 * r + 4.0 * np.log(np.maximum(rs, 1e-300)) + 4.0",
           ("tests/test_properties_17.py::test_gresho_initial_state_is_gresho_chan_1990",),
           "Gresho ring pressure 4 ln r + 4 instead of 4 ln(5 r) (continuous at neither radius)"),
    Mutant("r17-study-key-ignores-version", "meshless/study.py",
           "    if version is not None:\n        obj[\"version\"] = to_jsonable(version, \"VERSION\")",
           "    if version is None:\n        obj[\"version\"] = to_jsonable(version, \"VERSION\")",
           ("tests/test_properties_17.py::test_case_key_depends_on_every_field",),
           "the study cache key leaves out the study VERSION (a bumped study reuses stale cases)"),
    Mutant("r17-counts-two-density-inner-lattice", "meshless/problems/counts.py",
           "return int(np.prod(nn)) - inside(nn) + inside(cin)",
           "return int(np.prod(nn)) - inside(nn) + inside(nn)",
           ("tests/test_memory.py::test_particle_count_equals_the_built_count",),
           "particle_count of a two-density set counts the inner region on the outer lattice"),
    Mutant("r17-plot-per-particle-size-only", "meshless/plot.py",
           "            ok = a.shape == (n,)\n",
           "            ok = a.size >= n\n",
           ("tests/test_bad_input_17.py::test_plot_refuses_snapshots_whose_arrays_disagree",),
           "meshless plot accepts any per-particle array with at least N entries"),
    Mutant("r17-io-directory-as-missing-npz", "meshless/io.py",
           "    if path.is_dir():\n        hint = \"\"",
           "    if path.is_dir() and path.is_file():\n        hint = \"\"",
           ("tests/test_bad_input_17.py::test_restart_paths_used_as_given",),
           "a directory given as a checkpoint is reported as a missing DIR.npz again"),
    Mutant("r17-convergence-hard-threshold", "meshless/hydro/efg/mass.py",
           "        if not (res < hard):",
           "        if not (res < 10.0 * hard):",
           ("tests/test_convergence.py::test_report_convergence_hard_threshold_is_an_error",),
           "efg's hard convergence threshold ten times too lax"),
    Mutant("r17-validate-accel-any-finite", "meshless/hydro/integrate.py",
           "bad = ~np.all(np.isfinite(a0), axis=1)",
           "bad = ~np.any(np.isfinite(a0), axis=1)",
           ("tests/test_bad_input_17.py::test_validate_problem_covers_rho_accel_eos",),
           "validate_problem lets an acceleration with one NaN component through"),
    # the report and the failure record (issue 18 item 7, issue 17 Deliver 5)
    Mutant("report-best-closer-to-one-signed", "meshless/report.py",
           '"closer to 1": lambda v: abs(v - 1.0)}',
           '"closer to 1": lambda v: v - 1.0}',
           ("tests/test_report.py::test_readme_report_reproduces_the_whole_results_block",),
           "'closer to 1' ranks the signed distance: the smallest value is bold, not the nearest"),
    Mutant("report-label-number-accepted", "meshless/report.py",
           "if label is not None and not isinstance(label, str):",
           "if label is not None and not isinstance(label, (str, int)):",
           ("tests/test_report.py::test_malformed_headline_field_is_named_and_left_out",),
           "a headline label that is a number passes the validation (and reaches the table)"),
    Mutant("failure-record-sample-time-wins", "meshless/study.py",
           'if rec.get("t_fail") is None and t is not None:',
           "if t is not None:",
           ("tests/test_study.py::test_failure_records_from_breakdown_attributes",),
           "the sample time a study was heading for replaces the time the Breakdown carries"),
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
