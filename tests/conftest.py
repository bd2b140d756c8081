"""Shared pytest helpers: running real YADE scripts headless.

`run_yade(script, *args, timeout=...)` runs ``yade -n -x script args`` in a
subprocess (Debian's YADE, its own Python) and returns the CompletedProcess;
it fails the test with YADE's output when the exit code is non-zero.
"""
import os
import shutil
import subprocess
import tempfile
import sys
from pathlib import Path

import pytest
from hypothesis import settings

# CI replays the same examples every run (a failure there is reproducible);
# local runs keep hypothesis's random exploration.
settings.register_profile("ci", derandomize=True)
if os.environ.get("CI"):
    settings.load_profile("ci")

REPO = Path(__file__).resolve().parents[1]
YADE = shutil.which("yade")
DEBIAN_PYTHON = "/usr/bin/python3"
# saved fills of the test scenes: one folder per test session, never the repository's cache
FILL_CACHE = Path(tempfile.mkdtemp(prefix="silo-test-fills-"))

requires_yade = pytest.mark.skipif(
    YADE is None and not os.environ.get("CI"),
    reason="Debian's yade is not installed (run `make setup`)",
)


def _run_yade(script, *args, timeout=600, threads=1, check=True, cwd=None):
    if YADE is None:
        pytest.fail("yade not found on PATH; `make setup` installs it")
    cmd = [YADE, "-n", f"-j{threads}", "-x", str(script), *map(str, args)]
    env = dict(os.environ, OMP_NUM_THREADS=str(threads), PYTHONDONTWRITEBYTECODE="1",
               SILO_FILL_CACHE=os.environ.get("SILO_FILL_CACHE", str(FILL_CACHE)))
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout,
                          cwd=cwd or REPO, env=env, stdin=subprocess.DEVNULL)
    if check and proc.returncode != 0:
        pytest.fail(f"{' '.join(cmd)} exited {proc.returncode}\n--- stdout\n"
                    f"{proc.stdout[-4000:]}\n--- stderr\n{proc.stderr[-4000:]}")
    return proc


@pytest.fixture
def run_yade():
    """Fixture form of `_run_yade` (see module docstring)."""
    return _run_yade


@pytest.fixture(scope="session")
def repo():
    return REPO


_TRUTH = {}


@pytest.fixture(scope="session")
def record():
    """record(alpha, beta, T=25, h_end=0.2, t_max=30, n=200, noise=0, seed=0) -> (t, y): n samples
    on [0, t_max] s of eq. (8) as the scheme extrapolated to N -> inf (the coverage bench's
    truth, Richardson 4096/8192/16384, cached per (alpha, beta)) with Gaussian noise (unit of h_end)."""
    import numpy as np
    from fracosc.bench_coverage import truth_curve

    def make(alpha, beta, T=25.0, h_end=0.2, t_max=30.0, n=200, noise=0.0, seed=0):
        if (alpha, beta) not in _TRUTH:
            _TRUTH[alpha, beta] = truth_curve(alpha, beta)
        tg, u = _TRUTH[alpha, beta]
        t = np.linspace(0.0, t_max, n)
        y = h_end * np.interp(np.clip(t / T, 0, 1), tg, u)
        return t, y + np.random.default_rng(seed).normal(0.0, noise, n)
    return make
