"""Shared pytest helpers: running real YADE scripts headless, and the analysis on synthetic records.

`run_yade(script, *args, timeout=...)` runs ``yade_scripts/yade-noremote -n -x script args`` (yade's
launcher without its network listeners) in a subprocess (Debian's YADE, its own Python) and returns the CompletedProcess;
it fails the test with YADE's output when the exit code is non-zero.
`run_analysis(tmp_path, dem, monkeypatch)` runs `python3 -m analysis` in-process on the records
in `dem` with a stand-in fracosc (`fake_fracosc`) whose alpha is a known function of the data.
"""
import atexit
import base64
import dataclasses
import math
import os
import shutil
import subprocess
import tempfile
import struct
import types
import xml.etree.ElementTree as ET
import zlib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import settings

# CI replays the same examples every run (a failure there is reproducible);
# local runs keep hypothesis's random exploration.
settings.register_profile("ci", derandomize=True)
if os.environ.get("CI"):
    settings.load_profile("ci")

REPO = Path(__file__).resolve().parents[1]
YADE = shutil.which("yade")
#: how the tests start YADE: yade's launcher imported as a module (no telnet console, no XML-RPC server)
YADE_NOREMOTE = str(REPO / "yade_scripts" / "yade-noremote")
DEBIAN_PYTHON = "/usr/bin/python3"
# saved fills of the test scenes: one folder per test session, never the repository's cache
FILL_CACHE = Path(tempfile.mkdtemp(prefix="silo-test-fills-"))
atexit.register(shutil.rmtree, FILL_CACHE, ignore_errors=True)      # not left behind in /tmp

requires_yade = pytest.mark.skipif(
    YADE is None and not os.environ.get("CI"),
    reason="Debian's yade is not installed (run `make setup`)",
)


def _run_yade(script, *args, timeout=600, threads=1, check=True, cwd=None):
    if YADE is None:
        pytest.fail("yade not found on PATH; `make setup` installs it")
    cmd = [YADE_NOREMOTE, "-n", f"-j{threads}", "-x", str(script), *map(str, args)]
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
    from bench.fracosc_coverage import truth_curve

    def make(alpha, beta, T=25.0, h_end=0.2, t_max=30.0, n=200, noise=0.0, seed=0):
        if (alpha, beta) not in _TRUTH:
            _TRUTH[alpha, beta] = truth_curve(alpha, beta)
        tg, u = _TRUTH[alpha, beta]
        t = np.linspace(0.0, t_max, n)
        y = h_end * np.interp(np.clip(t / T, 0, 1), tg, u)
        return t, y + np.random.default_rng(seed).normal(0.0, noise, n)
    return make


# ----------------------------------------------------------------------------- the analysis
#: the SYNTHETIC DEM records of the analysis tests
DATA = Path(__file__).resolve().parent / "data" / "synthetic"
FIGURES = ("fig4_bcrit", "fig5_wall_stress", "fig6_dry_discharge", "fig7_height_loss",
           "fig8_alpha_lambda", "early_warning", "fig_bridge_force")


@dataclasses.dataclass(frozen=True)
class _FakeFit:
    alpha: float
    beta: float
    alpha_se: float
    beta_se: float
    lam: float
    lam_se: float
    convention: str
    T: float
    h_end: float
    rmse: float
    success: bool
    message: str
    n_points: int


def fake_fracosc():
    """A stand-in with fracosc's contract whose alpha is a known function of the data."""
    def fit(t, hstar, *, T=None, h_end=None, convention="sect4", **_):
        t, hstar = np.asarray(t), np.asarray(hstar)
        alpha = round(0.5 + 0.5 * float(hstar.max()) / 0.215, 4)
        return _FakeFit(alpha, 2.0, 0.0123, 0.1, 3.0 if convention == "sect4" else 4.0, 0.5, convention,
                        float(t[-1]) if T is None else T, float(hstar[-1]) if h_end is None else h_end,
                        1e-3, True, "fake", len(t))

    def classify(alpha, **_):
        return "mass flow" if alpha >= 0.9 else ("blocked" if alpha <= 0.6 else "irregular flow")

    def solve(alpha, beta, N=1000, T=1.0, h_end=1.0, **_):
        t = np.linspace(0, T, N + 1)
        return t, h_end * t / T

    return types.SimpleNamespace(fit=fit, classify=classify, solve=solve)


def assert_refused(proc, code, needles, absent):
    """A run refused before any work: exit `code`, every needle in its stderr, `absent` not created."""
    assert proc.returncode == code, proc.stderr[-2000:]
    for needle in needles:
        assert needle in proc.stderr, proc.stderr[-2000:]
    assert not Path(absent).exists()


def write_table(path, cases):
    """A yade-batch sweep table naming `cases`."""
    path.write_text("description cstar\n" + "".join(f"{c} 0\n" for c in cases))
    return path


def run_analysis(tmp_path, dem, monkeypatch=None, fake=True, extra=(), cases=None):
    """analysis main() on `dem` with a sweep table of `cases` (default: the case directories in
    dem), fracosc replaced by `fake_fracosc` (fake=True); (exit code, results dir, figures dir)."""
    from analysis import __main__ as entry
    from analysis.alpha import fitting
    if monkeypatch is not None and fake:
        monkeypatch.setattr(fitting, "load_fracosc", lambda: (fake_fracosc(), None))
    res, figs = tmp_path / "results", tmp_path / "figures"
    res.mkdir(exist_ok=True)
    if cases is None:
        cases = sorted(p.name for p in Path(dem).iterdir() if p.is_dir()) if Path(dem).is_dir() else []
    table = write_table(tmp_path / "sweep.table", cases or ["none"])
    code = entry.main(["--results", str(res), "--figures", str(figs), "--dem", str(dem),
                       "--sweep-table", str(table), *extra])
    return code, res, figs


# ----------------------------------------------------------------------------- VTK files
TYPES = {"Float64": "<f8", "Float32": "<f4", "Int32": "<i4", "Int64": "<i8", "UInt8": "u1", "UInt32": "<u4"}


def read_vtu(path):
    """(Piece attributes, {array name: (n, components) array}) of a VTK XML UnstructuredGrid
    with base64 appended data compressed by vtkZLibDataCompressor (UInt32 headers)."""
    root = ET.parse(path).getroot()
    assert root.get("compressor") == "vtkZLibDataCompressor" and root.get("header_type") == "UInt32"
    appended = root.find("AppendedData")
    assert appended.get("encoding") == "base64"
    text = appended.text.strip()
    assert text.startswith("_")
    text = text[1:]
    arrays = {}
    for da in root.iter("DataArray"):
        off = int(da.get("offset"))
        n_blocks = struct.unpack("<I", base64.b64decode(text[off:off + 8])[:4])[0]
        head_len = 4 * math.ceil(4 * (3 + n_blocks) / 3)          # the header is encoded on its own
        head = struct.unpack(f"<{3 + n_blocks}I", base64.b64decode(text[off:off + head_len])[:4 * (3 + n_blocks)])
        sizes = head[3:]
        raw = base64.b64decode(text[off + head_len:off + head_len + 4 * math.ceil(sum(sizes) / 3)])
        blocks, pos = [], 0
        for size in sizes:
            blocks.append(zlib.decompress(raw[pos:pos + size]))
            pos += size
        values = np.frombuffer(b"".join(blocks), TYPES[da.get("type")])
        arrays[da.get("Name")] = values.reshape(-1, int(da.get("NumberOfComponents", 1)))
        arrays[da.get("Name") + ".range"] = tuple(float(da.get(k, "").strip() or "nan") for k in ("RangeMin", "RangeMax"))
    return root.find("UnstructuredGrid/Piece").attrib, arrays


#: the test files that take a minute or more of CPU, longest first (measured with --durations=0 on
#: the 2-core machine): collected first, so that the xdist workers of `make test` (--dist loadfile
#: --no-loadscope-reorder) start with them and finish together; the other files follow by name
LONGEST_FILES = ("test_shear_box.py", "test_transition.py", "test_sweep_dask.py", "test_silo_scene.py",
                 "test_fracosc_fitting.py", "test_analysis_main_failures.py", "test_slurm_cluster.py",
                 "test_readme.py", "test_fracosc_answers.py")


def pytest_collection_modifyitems(config, items):
    rank = {name: i for i, name in enumerate(LONGEST_FILES)}
    items.sort(key=lambda item: rank.get(item.path.name, len(LONGEST_FILES)))   # stable: a file's order kept
