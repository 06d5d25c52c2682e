"""The cost study (studies/cost.py) end to end in its quick mode, on a reduced case list.

Asserts the tables it writes and the numbers in them that do not depend on the machine: every
configuration has a row, the efg phase shares of a step add up to at most the step (the phases
are timed inside it) and to most of it, the iterations per mass solve (ilu) stay within the measured bands, Sod's L1
falls with n for every scheme, and efg keeps the square exact while ssph does not.
"""
import csv

import pytest

from meshless import study


def _rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def cost_run(tmp_path_factory):
    mod = study.load_study("cost")
    mp = pytest.MonkeyPatch()
    mp.setattr(mod, "SIZES_QUICK", (256,))
    mp.setattr(mod, "SOD_QUICK", (50, 100))
    # n = 12 (252 particles), not 8: since issue 20 ssph defaults to the quintic at 40
    # neighbours, and the 112 particles of n = 8 need H larger than half the periodic box
    # (the case errored); at n = 12 ssph's shape error is 0.31 (> 0.05), efg stays exact
    mp.setattr(mod, "SQUARE_QUICK", (12,))
    mp.setattr(mod, "schemes", lambda: ("ssph", "efg"))
    out = tmp_path_factory.mktemp("cost")
    try:
        run = study.run_study(mod, quick=True, workers=1, out=out, progress=False)
    finally:
        mp.undo()
    return run, out / "cost"


def test_every_configuration_has_a_row(cost_run):
    run, out = cost_run
    assert run.ok and run.computed == 4 + 4 + 2
    step = _rows(out / "step_time.csv")
    assert sorted((r["scheme"], r["frame"]) for r in step) == [
        ("efg", "rebuild_every=10"), ("efg", "total"), ("efg", "updated"), ("ssph", "")]
    assert all(float(r["s_per_step"]) > 0 and int(r["N"]) == 256 for r in step)
    for f in ("step_time.png", "efg_breakdown.png", "work_precision.png"):
        assert (out / f).stat().st_size > 2000
    assert len((out / "step_time.md").read_text().splitlines()) == 2 + 4


def test_efg_breakdown_and_iterations(cost_run):
    _, out = cost_run
    shares = {}
    for r in _rows(out / "efg_breakdown.csv"):
        shares.setdefault(r["frame"], []).append(float(r["share"]))
    assert set(shares) == {"updated", "rebuild_every=10", "total"}
    for frame, s in shares.items():
        assert 0.5 < sum(s) <= 1.0 + 1e-9, (frame, s)
    its = {r["frame"]: float(r["its_per_solve"]) for r in _rows(out / "step_time.csv")
           if r["scheme"] == "efg"}
    # mass="ilu" with the ILU(Phi) of the reference operator: 2 sweeps per solve (measured 2.0
    # at N = 256 and 1e3; cg-ilu's CG took 2 iterations, each twice a sweep's triangular
    # solves); the updated frame keeps an ILU for 10 steps while Phi changes every step, so its
    # sweeps stop contracting and CG goes on from them (measured 10.8 at N = 256, 9.4 at 1e3;
    # cg-ilu 10.0 and 9.5)
    assert its["total"] <= 3 and its["rebuild_every=10"] <= 3, its
    assert its["updated"] <= 15, its


def test_work_precision_numbers(cost_run):
    _, out = cost_run
    wp = _rows(out / "work_precision.csv")
    sod = {(r["scheme"], int(r["n"])): float(r["error"]) for r in wp if r["problem"] == "sod"}
    for s in ("ssph", "efg"):
        assert sod[(s, 100)] < 0.8 * sod[(s, 50)], sod
    square = {r["scheme"]: float(r["error"]) for r in wp if r["problem"] == "square"}
    assert square["efg"] < 1e-12
    assert square["ssph"] > 0.05
    assert all(float(r["cpu_s"]) > 0 for r in wp)
