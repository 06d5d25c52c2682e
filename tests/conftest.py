"""Shared pytest configuration.

Hypothesis runs derandomized by default (profile ``ci``): the property tests explore the same
examples on every run, so a submission's CI cannot turn red on an example no earlier run saw.
``HYPOTHESIS_PROFILE=explore python -m pytest`` searches with fresh random examples (and more
of them) to look for new counterexamples; add any it finds as explicit ``@example`` cases.
"""
import os

# at least two numba threads, so tests/test_threads_and_skin.py can run the parallel path with 2
# threads even on a one-core machine (on two or more cores this is numba's own default)
os.environ.setdefault("NUMBA_NUM_THREADS", str(max(2, os.cpu_count() or 1)))

from hypothesis import settings  # noqa: E402

# pytest-xdist workers share the cores as the study workers do (meshless.study.worker_threads):
# two workers on two cores each running numba's two GNU OpenMP threads put four spinning threads
# on two cores. Tests of the multi-threaded paths set their thread count themselves
# (tests/test_threads_and_skin.py, test_steploop.py, test_mfm.py).
if os.environ.get("PYTEST_XDIST_WORKER"):
    import numba  # noqa: E402

    from meshless.study import worker_threads  # noqa: E402

    numba.set_num_threads(worker_threads(int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))))

settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True)
settings.register_profile("explore", derandomize=False, deadline=None, max_examples=500)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
