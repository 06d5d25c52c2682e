"""The conformance table of every scheme in hydro.SCHEMES, pinned (issue 21, "must show").

``meshless.testing.conformance(scheme, size="ci")`` for the eight schemes: which properties
each passes (exactly the pinned set), every claim holds, and the measured numbers:
round-off quantities as bounds, orders within 0.05, blips within 5% (the runs are
deterministic: fixed steps or CFL steps from fixed initial conditions, no round-off-seeded
instability over these short times).

What the table says (measured, CI sizes, at the library defaults of issue 20: the SPH family on
the quintic at 40 neighbours with the Morris & Monaghan switch x Balsara in 2D, ssph / ssph-ac
on the quintic at 6 in 1D, disph / ydisph / spsph on the cubic at 8 with the switch's floor
0.3, ve classic in 1D; mfm's conserved-variable KDK; efg's issue-19 viscosity):

* every scheme conserves momentum to round-off (<= 1e-16 relative) and the masses bitwise; mfm
  and efg as exactly as the SPH family;
* the SPH family fails linear consistency: the pressure force on a lattice jittered by 0.1
  spacings diverges as h -> 0 at a fixed neighbour number (order -0.90 .. -0.97). So does mfm
  (-0.96: its effective faces do not sum to zero on an irregular set, although its gradient
  estimator is exact for linear fields); efg's error is bounded (6e-2) but does not converge
  (order 0.10);
* sound-wave order: mfm 1.95 (1D), 1.90 (2D), efg 2.00 / 1.74; the SPH family 0.89-1.59 in
  1D (ve, on the classic constant alpha = 1, the lowest) and 1.3-1.75 in 2D, except ve and
  spsph, whose 2D order is 2.7 / 2.6 (the switch lets the viscosity decay: these fits pass
  the 1.8 bound although neither scheme claims it);
* contact blip (1D, contrast 4, n = 60, t = 0.25): ssph 0.50 and ve 0.77 fail the 0.2 bound,
  the others pass (efg 0 exactly: its nodes carry u and the pressure is uniform);
* efg is not Galilean invariant in its default 2D frame (operators frozen for 10 steps):
  the boosted run differs by 1.2e-2 (v relative), against ~6e-15 with ``rebuild_every=0``;
* energy: second order in dt (log2 ratio 2.04-2.09) for the SPH family; efg and mfm (its KDK
  on conserved variables, issue 20) conserve total energy to round-off (efg 9.0e-15, mfm
  4.5e-16), so their row shows the error, not an order (the suite's "exact" branch);
* restart bitwise for all; the compiled step loop bitwise the Python step for the six (Z, y)
  schemes (n/a for mfm and efg); every bad input a ValueError naming the value.

Re-pinned after the merge of issues 19, 20 and 21 (old -> new; the defaults and the schemes
changed on purpose, the runs are deterministic):

=========  ==============================================================================
ssph       energy 2.044 -> 2.074, linear_consistency -0.8621 -> -0.8960, soundwave_1d
           0.9332 -> 1.590, soundwave_2d 0.526 -> 1.524, contact 0.4924 -> 0.5020
ssph-ac    energy 2.049 -> 2.079, linear_consistency -0.8621 -> -0.8960, soundwave_1d
           0.9332 -> 1.590, soundwave_2d 0.5261 -> 1.524, contact 0.1779 -> 0.1252
disph      energy 2.064 -> 2.037, linear_consistency -0.8821 -> -0.9413, soundwave_1d
           0.9842 -> 1.430, soundwave_2d 0.6029 -> 1.748, contact 0.09234 -> 0.1017
ydisph     energy 2.013 -> 2.074, linear_consistency -0.9287 -> -0.9697, soundwave_1d
           0.9211 -> 1.066, soundwave_2d 0.5483 -> 1.295, contact 0.107 -> 0.1158
ve         energy 2.057 -> 2.078, linear_consistency -0.8634 -> -0.9039, soundwave_1d
           0.8924 (1D unchanged: classic), soundwave_2d 0.5862 -> 2.689 (now passes),
           contact 0.7711 (unchanged)
spsph      energy 2.073 -> 2.089, linear_consistency -0.9102 -> -0.9088, soundwave_1d
           0.9528 -> 1.040, soundwave_2d 0.5902 -> 2.636 (now passes), contact 0.1195 ->
           0.1142
efg        galilean 0.01087 -> 0.01163, linear_consistency 0.1037 (unchanged), soundwave_1d
           0.9277 -> 2.000 (now passes), soundwave_2d 0.7636 -> 1.741, contact 0;
           energy error 3.8e-15 -> 9.0e-15 (bound 1e-14 -> 2e-14)
mfm        energy order 1.911 -> exact (error 4.5e-16: checked as round-off, < 1e-14),
           linear_consistency -0.9394 -> -0.9625, soundwave_1d 1.921 -> 1.949, soundwave_2d
           1.861 -> 1.895, contact 0.1175 -> 0.1300
=========  ==============================================================================
"""
import numpy as np
import pytest

from meshless.hydro import SCHEMES
from meshless.testing import conformance
from meshless.testing.suite import BAD_INPUTS, PROPERTIES

#: measured at size "ci": property -> value (round-off rows: None, checked as bounds below)
PINNED = {
    "ssph": dict(energy=2.074, linear_consistency=-0.8960, soundwave_1d=1.590,
                 soundwave_2d=1.524, contact=0.5020),
    "ssph-ac": dict(energy=2.079, linear_consistency=-0.8960, soundwave_1d=1.590,
                    soundwave_2d=1.524, contact=0.1252),
    "disph": dict(energy=2.037, linear_consistency=-0.9413, soundwave_1d=1.430,
                  soundwave_2d=1.748, contact=0.1017),
    "ydisph": dict(energy=2.074, linear_consistency=-0.9697, soundwave_1d=1.066,
                   soundwave_2d=1.295, contact=0.1158),
    "ve": dict(energy=2.078, linear_consistency=-0.9039, soundwave_1d=0.8924,
               soundwave_2d=2.689, contact=0.7711),
    "spsph": dict(energy=2.089, linear_consistency=-0.9088, soundwave_1d=1.040,
                  soundwave_2d=2.636, contact=0.1142),
    # efg with its 2D default of stop 34 (the geometric-volume coupling, the quarter linear
    # viscosity term): soundwave_2d 1.741 -> 1.924 (it passes now), galilean 0.01163 -> 0.01064
    "efg": dict(galilean=0.01064, linear_consistency=0.1037, soundwave_1d=2.000,
                soundwave_2d=1.924, contact=0.0),
    # energy: exact to round-off since mfm's own KDK on conserved variables (was order 1.911)
    "mfm": dict(linear_consistency=-0.9625, soundwave_1d=1.949, soundwave_2d=1.895,
                contact=0.1300),
}
#: the properties each scheme fails (every other one passes, or is n/a: engines)
FAILS = {
    "ssph": {"linear_consistency", "soundwave_1d", "soundwave_2d", "contact"},
    "ssph-ac": {"linear_consistency", "soundwave_1d", "soundwave_2d"},
    "disph": {"linear_consistency", "soundwave_1d", "soundwave_2d"},
    "ydisph": {"linear_consistency", "soundwave_1d", "soundwave_2d"},
    "ve": {"linear_consistency", "soundwave_1d", "contact"},
    "spsph": {"linear_consistency", "soundwave_1d"},
    "efg": {"galilean", "linear_consistency"},
    "mfm": {"linear_consistency"},
}
#: schemes whose total energy is exact to round-off (the energy row shows the error): its bound
EXACT_ENERGY = {"efg": 2e-14, "mfm": 1e-14}
COMPILED = {"ssph", "ssph-ac", "disph", "ydisph", "ve", "spsph"}
ORDERS = ("energy", "linear_consistency", "soundwave_1d", "soundwave_2d")


def check_table(scheme):
    t = conformance(scheme, size="ci")
    print(t)
    assert [r.property for r in t.rows] == list(PROPERTIES)
    t.assert_claims()
    assert t.failed == FAILS[scheme]
    na = {r.property for r in t.rows if r.passed is None}
    assert na == (set() if scheme in COMPILED else {"engines"})
    # conservation to round-off, masses bitwise, for every scheme (mfm, efg included)
    assert t["momentum"].measured < 2e-16 and t["mass"].measured == 0.0
    assert t["energy_identity"].measured < 1e-13 and t["uniform"].measured < 1e-14
    assert t["restart"].measured == 0.0
    if scheme in COMPILED:
        assert t["engines"].measured == 0.0
    if scheme != "efg":
        assert t["galilean"].measured < 1e-14
    if scheme in EXACT_ENERGY:                       # exact to round-off, not an order
        assert t["energy"].passed and t["energy"].measured < EXACT_ENERGY[scheme]
        assert "exact to round-off" in t["energy"].detail
    for name, want in PINNED[scheme].items():
        got = t[name].measured
        if name in ORDERS or name == "galilean":
            tol = 0.05 if name in ORDERS else 0.05 * want
            assert got == pytest.approx(want, abs=tol), (name, got, want)
        else:
            assert got == pytest.approx(want, rel=0.05, abs=1e-12), (name, got, want)
    for name in BAD_INPUTS:
        assert t[f"error:{name}"].passed, t[f"error:{name}"]
    return t


def test_every_scheme_is_pinned():
    assert set(PINNED) == set(FAILS) == set(SCHEMES)


@pytest.mark.parametrize("scheme", ["ssph", "mfm"])
def test_conformance_table(scheme):
    check_table(scheme)


@pytest.mark.slow
@pytest.mark.parametrize("scheme", [s for s in SCHEMES if s not in ("ssph", "mfm")])
def test_conformance_table_slow(scheme):
    check_table(scheme)


def test_claims_are_known_properties_and_unknown_claims_rejected():
    from meshless.hydro.sph import SSPH
    names = {p.claim or p.name for p in PROPERTIES.values()}
    for cls in SCHEMES.values():
        assert cls.claims <= names, (cls.name, cls.claims - names)

    class Boastful(SSPH):
        name = "boastful"
        claims = frozenset({"momentum", "exactness"})
    with pytest.raises(ValueError, match=r"claims unknown properties \['exactness'\]"):
        conformance(Boastful, properties=["momentum"])


def test_table_api_and_failing_claim_message():
    from meshless.hydro.sph import SSPH

    class Claims(SSPH):
        name = "ssph-claiming-contact"
        claims = SSPH.claims | {"contact"}
    t = conformance(Claims, properties=["mass", "contact", "engines"])
    assert t.scheme == "ssph-claiming-contact" and t.claimed == {"mass", "contact", "engines"}
    assert t.failed == {"contact"} and "mass" in t.passed
    # a subclass that only changes class attributes runs in the compiled loop too
    assert t["engines"].passed is True and t["engines"].measured == 0.0
    # ssph's blip at its 1D defaults (quintic, 6 neighbours, switch; issue 20): 0.5138 with the
    # claiming subclass (the defaults table gives it the SPH family's cubic at 8 by name; the
    # pinned ssph row is 0.5020), was 0.4924 on the cubic at 8 with constant alpha = 1
    with pytest.raises(AssertionError, match=r"fails 1 claimed property:\n contact: measured "
                                             r"0\.51\d\d, bound <= 0\.2"):
        t.assert_claims()
    md = t.markdown()
    assert "| contact | yes | **no** | 0.51" in md and "| engines | yes | yes | 0 |" in md
    rows = t.as_dicts()
    assert rows[1]["property"] == "contact" and rows[1]["passed"] is False
    with pytest.raises(ValueError, match="unknown property"):
        conformance("ssph", properties=["speed"])
    with pytest.raises(ValueError, match="size"):
        conformance("ssph", size="huge", properties=["mass"])
    assert np.isfinite(t.seconds)


def test_not_applicable_row():
    t = conformance("mfm", properties=["engines"])
    r = t["engines"]
    assert r.passed is None and r.measured is None and r.ok and "no compiled hooks" in r.detail
    assert "| engines | no | n/a | - |" in t.markdown()
