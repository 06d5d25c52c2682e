"""The test tiers of docs/testing.md: default, ``slow`` (in CI) and ``full`` (by hand).

``full(values, *names)`` gives a parametrize list whose ``names`` carry ``pytest.mark.full``: the
heaviest cases of a parametrised claim leave CI's budget (issue 21: the README's test command
under 15 minutes on two cores) while the others stay in the tier of the test. CI runs
``-m "not full"``, so a case marked both ``slow`` and ``full`` runs only by hand.
"""
import pytest


def full(values, *names):
    unknown = set(names) - set(values)
    if unknown:
        raise ValueError(f"tiers.full: {sorted(unknown)} are not among the values {list(values)}")
    return [pytest.param(v, marks=pytest.mark.full) if v in names else v for v in values]
