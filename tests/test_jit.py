"""Compilation helpers: serial and parallel builds stay distinct, also in the disk cache."""

import numpy as np
import pytest
from numba import prange

from wmr_gym.core.jit import PARALLEL_MIN_ROWS, batched
from wmr_gym.references.random_smooth import RandomSmoothFamily, _start_streams
from wmr_gym.sim import kernel as _kernel
from wmr_gym.tasks.tracking.stage import TRACKING_STAGE


def test_parallel_build_has_its_own_cache_entry():
    # numba keys its disk cache by name and line only: with one name the parallel
    # dispatcher loaded the serial machine code and never used a second thread
    kernels = [(k._serial, k._team) for k in (
        _kernel.step_kernel(_kernel.NO_STREAM, TRACKING_STAGE),
        _kernel.step_kernel(RandomSmoothFamily().stream_emitter, TRACKING_STAGE))]
    for serial, parallel in [*kernels, (_start_streams.serial, _start_streams.parallel)]:
        assert parallel.targetoptions.get("parallel") and not serial.targetoptions.get("parallel")
        assert (parallel._cache._cache_file._index_name
                != serial._cache._cache_file._index_name)


def test_batched_picks_the_build_by_rows_and_both_agree():
    def double(x, out):
        for i in prange(x.size):
            out[i] = 2.0 * x[i]

    fn = batched.at_least(3)(double)
    assert fn.min_rows == 3 and batched(double).min_rows == PARALLEL_MIN_ROWS
    x = np.arange(10.0)
    a, b = np.empty(10), np.empty(10)
    fn.serial(x, a)
    fn(10, x, b)  # 10 >= 3: the parallel build
    np.testing.assert_array_equal(a, 2 * x)
    np.testing.assert_array_equal(b, 2 * x)


@pytest.mark.slow
def test_kernel_builds_agree_and_run_without_reference_counting():
    import copy

    import gymnasium as gym

    import wmr_gym

    n = PARALLEL_MIN_ROWS + 88
    venv = gym.make_vec(wmr_gym.ENV_ID, num_envs=n)
    venv.reset(seed=3)
    sims = [venv.unwrapped.sim, copy.deepcopy(venv.unwrapped.sim)]
    # float64, as the envs hand actions to the kernel (check_action): float32 compiled
    # builds of their own that only this test used (about 20 s of a fresh clone's tests)
    acts = np.random.default_rng(0).uniform(-1, 1, (20, n, 2))
    kernel = _kernel.step_kernel(sims[0].emitter, TRACKING_STAGE)
    # one per family
    assert kernel is _kernel.step_kernel(RandomSmoothFamily().stream_emitter, TRACKING_STAGE)
    for sim, build in zip(sims, (kernel.serial, kernel.team), strict=True):
        for a in acts:
            build(sim.all_rows, *sim.kernel_arguments(a))
    for name in ("pose", "obs", "reward", "terminated", "error", "terms", "command"):
        np.testing.assert_array_equal(getattr(sims[0], name), getattr(sims[1], name), name)
    for build in (kernel._serial, kernel._team, kernel._reset):
        assert build.targetoptions.get("_nrt") is False


def test_rebound_builds_are_named_by_their_helpers_source_and_layout(tmp_path, monkeypatch):
    # numba's disk cache checks only the compiled function's own file: a build that
    # inlines a helper from another file, or indexes a layout declared elsewhere, must
    # get a new cache name when either changes, or it would load stale machine code
    import importlib
    import sys

    from wmr_gym.core.jit import rebind_globals

    def kernel():  # pragma: no cover - never called
        return helper()  # noqa: F821

    monkeypatch.syspath_prepend(str(tmp_path))
    names = []
    for body in ("return 1", "return 2"):
        (tmp_path / "helper_mod.py").write_text(f"def helper():\n    {body}\n")
        sys.modules.pop("helper_mod", None)
        helper = importlib.import_module("helper_mod").helper
        names.append(rebind_globals(kernel, helper=helper).__qualname__)
    assert names[0] != names[1]
    assert (rebind_globals(kernel, helper=helper, _layout="a").__qualname__
            != rebind_globals(kernel, helper=helper, _layout="b").__qualname__)
    assert (rebind_globals(kernel, helper=helper, _layout="a").__qualname__
            == rebind_globals(kernel, helper=helper, _layout="a").__qualname__)


def test_a_tree_cached_build_is_named_by_every_file_of_its_call_tree(tmp_path, monkeypatch):
    # the caller's file is unchanged; the helper's helper, two files away, changes
    import importlib
    import sys

    from wmr_gym.controllers import mpc, mpc_posture
    from wmr_gym.core.jit import call_tree_files, rebind_globals, tree_cached_jit

    def kernel():  # pragma: no cover - never called
        return middle()  # noqa: F821

    monkeypatch.syspath_prepend(str(tmp_path))
    (tmp_path / "caller_mod.py").write_text(
        "from middle_mod import middle\n\ndef caller():\n    return middle()\n")
    (tmp_path / "middle_mod.py").write_text(
        "from numba import njit\nfrom leaf_mod import leaf\n\n"
        "@njit\ndef middle():\n    return leaf()\n")
    names, rebound = [], []
    # values of other lengths: Python's bytecode cache tells a rewritten file from the
    # old one by its size and its mtime in seconds
    for value in (1, 22):
        (tmp_path / "leaf_mod.py").write_text(f"from numba import njit\n\n@njit\n"
                                              f"def leaf():\n    return {value}\n")
        for name in ("caller_mod", "middle_mod", "leaf_mod"):
            sys.modules.pop(name, None)
        caller = importlib.import_module("caller_mod").caller
        assert [p.rsplit("/", 1)[-1] for p in call_tree_files(caller)] == [
            "caller_mod.py", "leaf_mod.py", "middle_mod.py"]
        build = tree_cached_jit(caller)
        names.append(build.py_func.__qualname__)
        assert build() == value
        # a kernel that binds the middle helper is named after the leaf too
        rebound.append(rebind_globals(
            kernel, middle=importlib.import_module("middle_mod").middle).__qualname__)
    assert names[0] != names[1] and rebound[0] != rebound[1]
    # MPC's builds read the model, the QP solver and the trigonometry of other files
    tree = {p.replace("\\", "/").rsplit("wmr_gym/", 1)[-1]
            for p in call_tree_files(mpc._rti_batch_plain)}
    assert {"controllers/mpc_model.py", "core/qp.py", "core/trig.py"} <= tree
    assert "controllers/mpc.py" in {p.replace("\\", "/").rsplit("wmr_gym/", 1)[-1]
                                    for p in call_tree_files(mpc_posture._regulate_batch_plain)}
