"""Sod's star state measured on a run (docs/fidelity.md, "Sod, t = 0.2"), for the tests.

Toro (2009) Table 4.2, test 1: p* = 0.30313, u* = 0.92745, rho*L = 0.42632, rho*R = 0.26557.
The plateaus at t = 0.2 (interface at x = 0): left 0.03 < x < x_c - 0.03, right
x_c + 0.03 < x < 0.32, x_c = u* t the contact; p* and u* are means over both, rho*L and rho*R
over their own side.  The fan's tail is at (u* - c*L) t = -0.014 and the shock at 0.350, so both
windows sit on the plateaus.
"""
import numpy as np

TORO_1 = {"p": 0.30313, "u": 0.92745, "rhoL": 0.42632, "rhoR": 0.26557}


def star_state(state, t=0.2):
    """{p, u, rhoL, rhoR}: the plateau means of a 1D Sod state (module docstring)."""
    x = state.x[:, 0]
    xc = TORO_1["u"] * t
    left = (x > 0.03) & (x < xc - 0.03)
    right = (x > xc + 0.03) & (x < 0.32)
    both = left | right
    return {"p": float(np.mean(state.p[both])), "u": float(np.mean(state.v[both, 0])),
            "rhoL": float(np.mean(state.rho[left])), "rhoR": float(np.mean(state.rho[right]))}


def density_gap(state, t=0.2):
    """{L, R}: the plateau mean of the scheme's density m/V over that of the particles' own
    spacing m/dx (dx = (x_{i+1} - x_{i-1}) / 2), minus 1, in the star_state windows. A
    kernel-sum density matches the spacing on a plateau; an evolved volume (ve) or pseudo-density
    (spsph) that left the geometry at the shock does not (docs/fidelity.md, "Sod")."""
    x = state.x[:, 0]
    o = np.argsort(x)
    xs = x[o]
    dx = np.empty_like(xs)
    dx[1:-1] = 0.5 * (xs[2:] - xs[:-2])
    dx[0], dx[-1] = dx[1], dx[-2]
    rho, geo = state.rho[o], state.m[o] / dx
    xc = TORO_1["u"] * t
    win = {"L": (xs > 0.03) & (xs < xc - 0.03), "R": (xs > xc + 0.03) & (xs < 0.32)}
    return {k: float(rho[w].mean() / geo[w].mean() - 1.0) for k, w in win.items()}


def assert_star_within(state, rel, label=""):
    """Every star value within ``rel`` of Toro's; returns the measured dict."""
    got = star_state(state)
    for k, exact in TORO_1.items():
        assert abs(got[k] / exact - 1) < rel, (f"{label}: {k}* = {got[k]:.5f}, Toro's {exact} "
                                               f"(relative {got[k] / exact - 1:+.2e} > {rel})")
    return got
