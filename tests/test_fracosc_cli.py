"""fracosc command line and the package under Debian's /usr/bin/python3 (YADE's Python)."""
import json
import os
from pathlib import Path
import subprocess
import sys

import numpy as np
import pytest

from fracosc import fit, solve
from fracosc.__main__ import main, read_record

REPO = Path(__file__).resolve().parents[1]
DEBIAN_PYTHON = "/usr/bin/python3"


def write_dem_record(path, alpha=0.8, beta=3.0, T=0.9, h_bed=0.21, m_bed=0.68, t_end=1.0, n=120):
    """A record in the project's DEM format (results/dem/<case>/record.csv), from eq. (16)."""
    t = np.linspace(0.0, t_end, n)
    ts, hs = solve(alpha, beta, N=2000, T=1.0, h_end=1.0)
    loss = np.interp(np.clip(t / T, 0, 1), ts, hs)
    h_m = h_bed * (1 - loss)
    mass = m_bed * (1 - loss)
    n_in = np.round(3000 * (1 - loss)).astype(int)
    rows = ["t_s,h_m,mass_in_silo_kg,n_in_silo"] + [
        f"{a:.4f},{b:.6f},{c:.6f},{d}" for a, b, c, d in zip(t, h_m, mass, n_in)]
    path.write_text("\n".join(rows) + "\n")
    return path


def test_cli_solve_writes_csv_equal_to_api(tmp_path):
    out = tmp_path / "h.csv"
    assert main(["solve", "--alpha", "0.7", "--beta", "2", "--N", "50", "--T", "0.88",
                 "--h-end", "0.215", "--out", str(out)]) == 0
    data = np.loadtxt(out, delimiter=",", comments="#", skiprows=2)
    t, h = solve(0.7, 2.0, N=50, T=0.88, h_end=0.215)
    np.testing.assert_allclose(data[:, 0], t, rtol=1e-15)
    np.testing.assert_allclose(data[:, 1], h, rtol=1e-15)
    assert [p.name for p in tmp_path.iterdir()] == ["h.csv"]   # no temporary left behind


def test_cli_solve_bad_input_exit_2_and_no_file(tmp_path, capsys):
    out = tmp_path / "h.csv"
    assert main(["solve", "--alpha", "1.5", "--beta", "2", "--out", str(out)]) == 2
    assert "alpha" in capsys.readouterr().err
    assert not out.exists()


def test_read_record_height_and_mass_loss(tmp_path):
    rec = write_dem_record(tmp_path / "record.csv")
    t, loss, unit = read_record(rec)
    assert unit == "m" and loss[0] == 0.0 and loss[-1] == pytest.approx(0.21, abs=1e-6)
    t, loss, unit = read_record(rec, mass_col="mass_in_silo_kg")
    assert unit == "kg" and loss[-1] == pytest.approx(0.68, abs=1e-6)
    with pytest.raises(ValueError, match="no column 'h'"):
        read_record(rec, height_col="h")


def test_cli_fit_dem_record_prints_parameters_json_and_plot(tmp_path, capsys):
    rec = write_dem_record(tmp_path / "record.csv")
    js, png = tmp_path / "fit.json", tmp_path / "fit.png"
    assert main(["fit", str(rec), "--json", str(js), "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    for word in ("alpha", "beta*", "lambda", "regime", "irregular flow"):
        assert word in out
    res = json.loads(js.read_text())
    t, loss, _ = read_record(rec)
    direct = fit(t, loss)
    assert res["alpha"] == pytest.approx(direct.alpha, rel=1e-12)
    assert res["alpha"] == pytest.approx(0.8, abs=0.01)
    assert res["T"] == pytest.approx(0.9, abs=0.01)
    assert res["regime"] == "irregular flow"
    pytest.importorskip("matplotlib")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.slow
def test_cli_fit_mass_column_partial(tmp_path, capsys):
    rec = write_dem_record(tmp_path / "record.csv", t_end=0.7)
    assert main(["fit", str(rec), "--mass-col", "mass_in_silo_kg", "--partial"]) == 0
    out = capsys.readouterr().out
    assert "partial" in out and "kg" in out


def _debian_has_numpy_scipy():
    if not os.path.exists(DEBIAN_PYTHON):
        return False
    proc = subprocess.run([DEBIAN_PYTHON, "-c", "import numpy, scipy"], capture_output=True)
    return proc.returncode == 0


@pytest.mark.skipif(not _debian_has_numpy_scipy(), reason="/usr/bin/python3 lacks numpy/scipy")
@pytest.mark.slow
def test_runs_under_debian_python_and_agrees():
    script = (
        "import sys, json, warnings; sys.path.insert(0, sys.argv[1]); warnings.simplefilter('error')\n"
        "import numpy, scipy, fracosc\n"
        "t, h = fracosc.solve(0.7, 3.0, N=600)\n"
        "t2, h2 = fracosc.solve(0.4, 2.0, N=40, method='dense')\n"
        "r = fracosc.fit(t[::6], h[::6], T=1.0, h_end=1.0)\n"
        "print(json.dumps(dict(np=numpy.__version__, h=h.tolist(), h2=h2.tolist(), alpha=r.alpha, "
        "regime=str(fracosc.classify(r.alpha)))))\n")
    proc = subprocess.run([DEBIAN_PYTHON, "-c", script, str(REPO)], capture_output=True, text=True,
                          timeout=120, env=dict(os.environ, PYTHONDONTWRITEBYTECODE="1"))
    assert proc.returncode == 0, proc.stderr
    res = json.loads(proc.stdout.strip().splitlines()[-1])
    _, h = solve(0.7, 3.0, N=600)
    _, h2 = solve(0.4, 2.0, N=40, method="dense")
    np.testing.assert_allclose(res["h"], h, rtol=0, atol=1e-12)
    np.testing.assert_allclose(res["h2"], h2, rtol=0, atol=1e-13)
    assert res["alpha"] == pytest.approx(fit(np.linspace(0, 1, 601)[::6], h[::6], T=1.0, h_end=1.0).alpha, abs=1e-6)
    assert res["regime"] == "irregular flow"
    if sys.version_info[:2] == (3, 11):
        assert res["np"].startswith("1.")        # it really ran the Debian numpy 1.x


@pytest.mark.skipif(not _debian_has_numpy_scipy(), reason="/usr/bin/python3 lacks numpy/scipy")
@pytest.mark.slow
def test_cli_under_debian_python(tmp_path):
    rec = write_dem_record(tmp_path / "record.csv")
    proc = subprocess.run([DEBIAN_PYTHON, "-m", "fracosc", "fit", str(rec)], capture_output=True, text=True,
                          timeout=120, cwd=REPO, env=dict(os.environ, PYTHONDONTWRITEBYTECODE="1"))
    assert proc.returncode == 0, proc.stderr
    assert "irregular flow" in proc.stdout
