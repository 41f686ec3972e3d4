"""A run keeps BLAS on one thread: no OpenBLAS worker spins beside JSBSim."""

import time

import pytest
import scipy.linalg  # noqa: F401 (scipy's own OpenBLAS, loaded before the test lists the pools)
from threadpoolctl import threadpool_info

from sim.engine.blas_threads import one_blas_thread
from sim.engine.run import run
from sim.engine.spec import RunSpec

pytestmark = pytest.mark.blas_threads


def test_one_blas_thread_limits_and_restores():
    # one_blas_thread loads scipy.linalg (its OpenBLAS is a second library beside numpy's); this
    # module imports it too, so that `before` lists every pool also when the test runs alone
    before = {lib["filepath"]: lib["num_threads"] for lib in threadpool_info() if lib["user_api"] == "blas"}
    assert before  # numpy and scipy bring OpenBLAS (wheels: one library each)
    with one_blas_thread():
        inside = [lib["num_threads"] for lib in threadpool_info() if lib["user_api"] == "blas"]
        assert inside and set(inside) == {1}
    after = {lib["filepath"]: lib["num_threads"] for lib in threadpool_info() if lib["user_api"] == "blas"}
    assert after == before


@pytest.mark.jsbsim
def test_a_run_uses_one_core():
    # a run's own small BLAS calls (the pilot's discretisation) would wake OpenBLAS workers,
    # which then busy-wait ~0.1 s, i.e. through the whole run (measured: 2x CPU per wall second)
    spec = RunSpec.from_scenario("pitch_step", delay="pade:4", duration=10.0)
    run(spec)  # JSBSim's first load
    time.sleep(0.3)  # let workers woken before this test go back to sleep
    cpu, wall = time.process_time(), time.perf_counter()
    run(spec)
    cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
    assert cpu < 1.3 * wall, (cpu, wall)
