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
