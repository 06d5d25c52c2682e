"""The scheme protocol (issue 18): registration, the typed Evaluation record, and the narrow,
read-only context the hooks receive instead of the engine."""
import dataclasses

import numpy as np
import pytest

from meshless import hydro, problems
from meshless.hydro import scheme as protocol
from meshless.hydro.integrate import Context
from meshless.hydro.sph import ZYScheme


def test_schemes_filled_only_by_registration_in_one_order():
    # the one scheme order of every table (the README's rows: mfm before efg)
    assert list(hydro.SCHEMES) == ["ssph", "ssph-ac", "disph", "ydisph", "ve", "spsph", "mfm",
                                   "efg"]
    assert hydro.SCHEMES is protocol.SCHEMES
    with pytest.raises(TypeError, match="not a Scheme subclass"):
        protocol.register(dict)
    with pytest.raises(ValueError, match="needs a class attribute name"):
        protocol.register(type("Nameless", (protocol.Scheme,), {}))
    with pytest.raises(ValueError, match="unknown scheme 'nope'; choose one of ssph, ssph-ac"):
        protocol.make("nope")


def test_evaluation_record_fields_and_defaults():
    req = [f.name for f in dataclasses.fields(protocol.Evaluation)
           if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING]
    assert req == ["F", "dU", "rho", "P", "c", "vsig"]
    e = protocol.Evaluation(*(np.zeros(2) for _ in req))
    assert e.dV is None and e.rates is None and e.h is None and e.info == {}


class Spy(ZYScheme):
    """SSPH that records what its hooks receive and tries to set the engine's time step."""

    name = "spy"
    seen = []

    def setup(self, sim):
        Spy.seen.append(type(sim))

    def evaluate(self, sim, x, v, u, V, alpha, t):
        Spy.seen.append(type(sim))
        with pytest.raises(AttributeError, match="read-only .*'dt_next'"):
            sim.dt_next = 1.0
        with pytest.raises(AttributeError, match="has no 'log'"):
            sim.log
        return super().evaluate(sim, x, v, u, V, alpha, t)


def test_hooks_receive_a_read_only_context_not_the_engine():
    Spy.seen.clear()
    prob = problems.get("sod", n=60)
    # ssph's settings passed to both runs: the defaults table gives ssph its own 1D entry
    # (quintic, 6 neighbours, switch floor 0.1) by name, and "spy" the SPH family's (cubic, 8,
    # floor 0.3), so at the defaults the two runs would differ (13 and 10 steps) by settings
    settings = {k: v for k, v in hydro.defaults("ssph", 1).items() if k != "source"}
    a = hydro.run(prob, scheme=Spy(), t_end=0.02, progress=False, **settings)
    assert Spy.seen and set(Spy.seen) == {Context}
    assert len(Spy.seen) == a.steps + 2          # setup, the first evaluation, one per step:
    assert "overrides evaluate()" in hydro.Simulation(prob, Spy()).scheme.compiled_hooks(None)
    b = hydro.run(prob, scheme="ssph", t_end=0.02, progress=False, **settings)
    assert a.steps == b.steps and np.array_equal(a.state.x, b.state.x)
