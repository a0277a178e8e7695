import os

# Tests run on the CPU; keep XLA from grabbing every core's worth of threads on small CI machines.
os.environ.setdefault("JAX_PLATFORMS", "cpu")
# XLA's multi-threaded Eigen pool on the CPU can wedge with every thread idle while a vmapped
# Cholesky-in-scan result is read (seen here in the GP fit after earlier tests, reproducibly in a full
# run; a known XLA CPU issue); single-threaded Eigen avoids it, for the test processes. The library
# itself turns off XLA's concurrency-optimised CPU scheduler (beliefjax/__init__.py), the cause found
# for the remaining hangs.
for _flag in ("--xla_cpu_multi_thread_eigen=false", "--xla_cpu_enable_concurrency_optimized_scheduler=false"):
    if _flag.split("=")[0] not in os.environ.get("XLA_FLAGS", ""):
        os.environ["XLA_FLAGS"] = f"{os.environ.get('XLA_FLAGS', '')} {_flag}".strip()

# Compilation is most of the suite's time on a 2-core machine (the planner step, the MJX hand, the GP fit).
# The tests check results, not speed, so XLA's CPU backend compiles without LLVM's optimisation passes
# (about 30 % less wall time for Table 1's tests, 2026-12-21), and one persistent compilation cache is
# shared by the session's processes (pytest-xdist's workers and the subprocesses they start), so a program
# that two test files compile the same is compiled once. Set BELIEFJAX_TEST_OPTIMIZED=1 to test the
# optimised build.
if os.environ.get("BELIEFJAX_TEST_OPTIMIZED") != "1" and "xla_backend_optimization_level" not in os.environ.get(
        "XLA_FLAGS", ""):
    os.environ["XLA_FLAGS"] = f"{os.environ['XLA_FLAGS']} --xla_backend_optimization_level=0"
_OWN_CACHE = None
if "JAX_COMPILATION_CACHE_DIR" not in os.environ:  # the first process (pytest's controller) makes it
    import tempfile

    _OWN_CACHE = tempfile.mkdtemp(prefix="beliefjax-test-xla-")
    os.environ["JAX_COMPILATION_CACHE_DIR"] = _OWN_CACHE  # inherited by the workers and subprocesses
    os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS", "0.5")


def pytest_sessionfinish(session, exitstatus):
    if _OWN_CACHE is not None:
        import shutil

        shutil.rmtree(_OWN_CACHE, ignore_errors=True)
