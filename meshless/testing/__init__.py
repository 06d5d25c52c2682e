"""meshless.testing: the consistency checks of meshless as a public toolkit.

Assertion helpers a test suite calls (each returns the measured number, or raises
``AssertionError`` naming the measured value, the bound and what to try), and a conformance
suite any hydro scheme can be held to::

    from meshless import testing
    testing.assert_order([16, 32, 64], errors, expected=2, band=0.15)
    table = testing.conformance("mfm")          # or a user's Scheme class / instance
    print(table)                                # property, claimed, passed, measured, bound
    table.assert_claims()                       # fails naming every claimed property that failed

The suite lives in :mod:`meshless.testing.suite` (properties, sizes, the table).
``pytest --meshless-scheme mypackage.module:MyScheme`` runs the conformance suite on a scheme,
one test id per property (the plugin, :mod:`meshless.testing.plugin`, is the only module here
that imports pytest). docs/testing-your-scheme.md is the worked example.

========================================  ======================================================
reproduction                              ``assert_reproduces_polynomials``,
                                          ``assert_partition_of_unity``, ``assert_linear_gradient``
conservation                              ``assert_conserves``, ``assert_antisymmetric_pairwise``
invariance                                ``assert_galilean_invariant``,
                                          ``assert_uniform_state_stays_uniform``
convergence                               ``convergence_order``, ``assert_order``
reproducibility                           ``assert_restart_bitwise``, ``assert_engines_agree``
conformance                               ``conformance``, ``PROPERTIES``, ``Table``
========================================  ======================================================
"""
from meshless.testing.asserts import (Order, assert_antisymmetric_pairwise, assert_conserves,
                                      assert_linear_gradient, assert_order,
                                      assert_partition_of_unity, assert_reproduces_polynomials,
                                      convergence_order)
from meshless.testing.suite import PROPERTIES, SIZES, Row, Table, conformance
from meshless.testing.runs import (assert_engines_agree, assert_galilean_invariant,
                                   assert_restart_bitwise, assert_uniform_state_stays_uniform,
                                   uniform_problem)

__all__ = ["assert_reproduces_polynomials", "assert_partition_of_unity", "assert_linear_gradient",
           "assert_conserves", "assert_antisymmetric_pairwise", "convergence_order", "Order",
           "assert_order", "assert_galilean_invariant", "assert_uniform_state_stays_uniform",
           "assert_restart_bitwise", "assert_engines_agree", "uniform_problem", "conformance",
           "PROPERTIES", "SIZES", "Table", "Row"]
