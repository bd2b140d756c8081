"""The guards of the fracosc command line: inputs that never pass silently.

Size (the row count decides before parsing), progress, outputs complete or absent, plain
numbers and the file named in every message, solve -> fit, a record cut off without
--partial, an emptied record is never "blocked", Ctrl-C. No test is timed.
"""
import errno
import json
import os
from pathlib import Path
import signal
import subprocess
import sys
import threading

import numpy as np
import pytest

from fracosc import classify, solve
from fracosc import __main__ as cli
from fracosc import cli_guards as guards

REPO = Path(__file__).resolve().parents[1]


def write_record(path, alpha=0.8, beta=3.0, T=1.0, h_bed=0.2, t_end=1.2, dt=0.01, noise=5e-4, seed=0, cut=None):
    """A height record t_s, h_m of eq. (8) (emptying at T, flat after) with Gaussian noise."""
    t = np.arange(0.0, t_end + 1e-9, dt)
    ts, hs = solve(alpha, beta, N=2000)
    loss = h_bed * np.interp(np.clip(t / T, 0, 1), ts, hs)
    loss = loss + np.random.default_rng(seed).normal(0, noise, t.size)
    loss[0] = 0.0
    if cut is not None:
        keep = t <= cut + 1e-9
        t, loss = t[keep], loss[keep]
    path.write_text("t_s,h_m\n" + "\n".join(f"{a:.4f},{h_bed - b:.6f}" for a, b in zip(t, loss)) + "\n")
    return path


def write_many_rows(path, n, chunk=1_000_000):
    """A record of n rows, t_s = i 1e-7 s, h_m of eq. (8) emptying at 0.9 of its duration:
    lines '0.iiiiiii,0.hhhhhh' written digit by digit with numpy (about 1 s for 10 M rows)."""
    ts, hs = solve(0.8, 3.0, N=2000)
    with open(path, "wb") as fh:
        fh.write(b"t_s,h_m\n")
        for start in range(0, n, chunk):
            i = np.arange(start, min(start + chunk, n), dtype=np.int64)
            loss = np.interp(np.clip(i / (0.9 * n), 0, 1), ts, hs)
            h = np.round(200000 * (1 - loss)).astype(np.int64)        # micrometres of 0.2 m
            buf = np.empty((i.size, 19), np.uint8)
            buf[:, 0], buf[:, 1], buf[:, 9], buf[:, 10], buf[:, 11], buf[:, 18] = 48, 46, 44, 48, 46, 10
            for k in range(7):
                buf[:, 8 - k] = 48 + (i // 10 ** k) % 10
            for k in range(6):
                buf[:, 17 - k] = 48 + (h // 10 ** k) % 10
            fh.write(buf.tobytes())
    return path


def one_line(capsys):
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


def no_parse(monkeypatch):
    """Make any parse of a record fail the test (the guard must decide before it)."""
    def refuse(*a, **kw):
        raise AssertionError("the record was parsed")
    monkeypatch.setattr(cli, "read_record_full", refuse)
    monkeypatch.setattr(cli, "observable_loss", refuse)


def no_fit(monkeypatch):
    def refuse(*a, **kw):
        raise AssertionError("the fit ran")
    monkeypatch.setattr(cli, "fit", refuse)


def files(folder):
    return sorted(p.name for p in Path(folder).iterdir())


# ------------------------------------------------------------------------------- 1. size
def test_ten_million_rows_refused_from_the_row_count_before_parsing(tmp_path, capsys, monkeypatch):
    big = tmp_path / "big.csv"
    big.write_bytes(b"t_s,h_m\n" + b"0,1\n" * 10_000_000)
    no_parse(monkeypatch)
    js = tmp_path / "fit.json"
    assert cli.main(["fit", str(big), "--json", str(js)]) == 2
    line = one_line(capsys)
    assert str(big) in line and "10,000,000 data rows" in line and "--decimate 100" in line
    assert "--decimate auto" in line and "limit of 100,000 rows" in line and "GB of memory" in line
    assert files(tmp_path) == ["big.csv"]


def test_row_count_exact_and_estimated(tmp_path, monkeypatch):
    rec = write_record(tmp_path / "r.csv")
    assert guards.count_rows(rec) == (121, True)
    rec.write_text(rec.read_text().rstrip("\n"))                       # no final line break
    assert guards.count_rows(rec) == (121, True)
    monkeypatch.setattr(guards, "COUNT_EXACT_MAX_BYTES", 100)           # estimated from the size
    rows, exact = guards.count_rows(rec)
    assert not exact and 100 < rows < 145


def test_max_rows_and_decimate(tmp_path, capsys):
    rec = write_record(tmp_path / "r.csv")                              # 121 data rows
    assert cli.main(["fit", str(rec), "--max-rows", "50"]) == 2
    line = one_line(capsys)
    assert "121 data rows" in line and "--decimate 3" in line
    js = tmp_path / "fit.json"
    assert cli.main(["fit", str(rec), "--max-rows", "50", "--decimate", "3", "--json", str(js)]) == 0
    cap = capsys.readouterr()
    assert "41 points, 1 row in 3" in cap.out and "kept 1 row in 3, 41 of about 121" in cap.err
    res = json.loads(js.read_text())
    assert res["n_points"] == 41 and res["decimate"] == 3 and res["rows_read"] == 41
    assert res["alpha"] == pytest.approx(0.8, abs=0.03)


def test_decimate_auto_keeps_at_most_the_limit(tmp_path, capsys):
    rec = write_record(tmp_path / "r.csv")
    assert cli.main(["fit", str(rec), "--max-rows", "40", "--decimate", "auto"]) == 0
    assert "kept 1 row in 4, 31 of about 121" in capsys.readouterr().err


@pytest.mark.slow
def test_ten_million_row_record_decimated_auto_is_fitted(tmp_path, capsys):
    big = write_many_rows(tmp_path / "big.csv", 10_000_000)
    js = tmp_path / "fit.json"
    assert cli.main(["fit", str(big), "--decimate", "auto", "--json", str(js), "--no-progress"]) == 0
    cap = capsys.readouterr()
    assert "kept 1 row in 1000, 10,000 of about 10,000,000" in cap.err
    res = json.loads(js.read_text())
    assert res["n_points"] == 10_000 and res["alpha"] == pytest.approx(0.8, abs=0.01)
    assert res["T"] == pytest.approx(0.9, abs=0.01)


# ------------------------------------------------------------------------------- 2. progress
def test_progress_lines_on_a_long_fit(tmp_path, capsys, monkeypatch):
    rec = write_record(tmp_path / "r.csv")
    monkeypatch.setattr(guards, "PROGRESS_FIRST_S", 0.0)
    monkeypatch.setattr(guards, "PROGRESS_EVERY_S", 0.01)
    printed = threading.Event()
    line = guards.Progress.line

    def line_and_signal(self, *a):
        printed.set()
        return line(self, *a)
    monkeypatch.setattr(guards.Progress, "line", line_and_signal)
    real_fit = cli.fit

    def long_fit(*a, **kw):                    # a fit that lasts until a progress line was printed
        assert printed.wait(60)
        return real_fit(*a, **kw)
    monkeypatch.setattr(cli, "fit", long_fit)
    assert cli.main(["fit", str(rec)]) == 0
    err = capsys.readouterr().err
    assert "fit: " in err and " elapsed" in err and "for 121 rows" in err and "Ctrl-C stops it" in err


def test_short_fit_is_quiet(tmp_path, capsys, monkeypatch):
    rec = write_record(tmp_path / "r.csv")
    t, loss, _ = cli.read_record(rec)
    done = cli.fit(t, loss, h_bed=0.2)
    monkeypatch.setattr(cli, "fit", lambda *a, **kw: done)          # returns at once
    assert cli.main(["fit", str(rec)]) == 0
    assert capsys.readouterr().err == ""


def test_progress_line_has_an_eta():
    p = guards.Progress("fit", 30.0, " for 5,000 rows")
    first = p.line(10.0, 10.0)
    assert "10 s elapsed, about 20 s left (estimated 30 s of CPU for 5,000 rows)" in first
    assert "Ctrl-C" in first
    assert "about 50 s left" in p.line(10.0, 5.0)          # 25 s of CPU left at 2 s of wall per CPU s
    p.lines = 1
    assert "longer than the 30 s of CPU estimated" in p.line(45.0, 40.0)


# ------------------------------------------------------------------------------- 3. outputs
def test_symlinked_output_writes_its_target(tmp_path, capsys):
    rec = write_record(tmp_path / "r.csv")
    target = tmp_path / "real.json"
    target.write_text("old\n")
    (tmp_path / "link.json").symlink_to("real.json")
    assert cli.main(["fit", str(rec), "--json", str(tmp_path / "link.json"), "--force"]) == 0
    assert (tmp_path / "link.json").is_symlink() and json.loads(target.read_text())["record"] == str(rec)
    assert files(tmp_path) == ["link.json", "r.csv", "real.json"]


def test_existing_output_refused_before_the_fit_unless_force(tmp_path, capsys, monkeypatch):
    rec = write_record(tmp_path / "r.csv")
    js = tmp_path / "fit.json"
    js.write_text("old\n")
    real_fit = cli.fit
    no_fit(monkeypatch)
    assert cli.main(["fit", str(rec), "--json", str(js)]) == 2
    line = one_line(capsys)
    assert str(js) in line and "exists; pass --force" in line and js.read_text() == "old\n"
    monkeypatch.setattr(cli, "fit", real_fit)
    assert cli.main(["fit", str(rec), "--json", str(js), "--force"]) == 0
    assert json.loads(js.read_text())["record"] == str(rec)
    assert files(tmp_path) == ["fit.json", "r.csv"]


def test_solve_out_refused_when_it_exists(tmp_path, capsys):
    out = tmp_path / "h.csv"
    out.write_text("keep\n")
    assert cli.main(["solve", "--alpha", "0.7", "--beta", "2", "--N", "20", "--out", str(out)]) == 2
    assert "exists; pass --force" in one_line(capsys) and out.read_text() == "keep\n"
    assert cli.main(["solve", "--alpha", "0.7", "--beta", "2", "--N", "20", "--out", str(out), "--force"]) == 0
    assert out.read_text().startswith("# fracosc solve")
    assert files(tmp_path) == ["h.csv"]


@pytest.mark.parametrize("bad", ["input", "missing folder", "same twice", "folder", "device"])
def test_unwritable_outputs_refused_before_the_fit(tmp_path, capsys, monkeypatch, bad):
    rec = write_record(tmp_path / "r.csv")
    no_fit(monkeypatch)
    args = {"input": ["--json", str(rec), "--force"],
            "missing folder": ["--json", str(tmp_path / "no" / "fit.json")],
            "same twice": ["--json", str(tmp_path / "a.png"), "--plot", str(tmp_path / "a.png")],
            "folder": ["--json", str(tmp_path)], "device": ["--json", os.devnull, "--force"]}[bad]
    before = rec.read_text()
    assert cli.main(["fit", str(rec), *args]) == 2
    line = one_line(capsys)
    assert {"input": "is the input record", "missing folder": "does not exist", "same twice": "named for two",
            "folder": "is a folder", "device": "not a regular file"}[bad] in line
    assert files(tmp_path) == ["r.csv"] and rec.read_text() == before


def _disk_full(path, text):
    """fsync_write_text on a disk that fills half way."""
    with open(path, "w") as fh:
        fh.write(text[: len(text) // 2])
    raise OSError(errno.ENOSPC, "No space left on device", str(path))


def test_full_disk_leaves_no_json_and_keeps_the_old_one(tmp_path, capsys, monkeypatch):
    rec = write_record(tmp_path / "r.csv")
    js = tmp_path / "fit.json"
    monkeypatch.setattr(guards, "fsync_write_text", _disk_full)
    assert cli.main(["fit", str(rec), "--json", str(js)]) == 2
    line = one_line(capsys)
    assert "No space left on device" in line and ".fit.json." in line
    assert files(tmp_path) == ["r.csv"]
    js.write_text("old\n")
    assert cli.main(["fit", str(rec), "--json", str(js), "--force"]) == 2
    assert files(tmp_path) == ["fit.json", "r.csv"] and js.read_text() == "old\n"


def test_plot_failure_leaves_neither_json_nor_plot(tmp_path, capsys, monkeypatch):
    matplotlib = pytest.importorskip("matplotlib")
    import matplotlib.figure
    rec = write_record(tmp_path / "r.csv")

    def savefig_full(self, fname, **kw):
        Path(fname).write_bytes(b"\x89PNG half")
        raise OSError(errno.ENOSPC, "No space left on device", str(fname))
    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", savefig_full)
    assert cli.main(["fit", str(rec), "--json", str(tmp_path / "fit.json"), "--plot", str(tmp_path / "fit.png")]) == 2
    assert "No space left" in capsys.readouterr().err
    assert files(tmp_path) == ["r.csv"]


def test_plot_format_refused_before_the_fit(tmp_path, capsys, monkeypatch):
    pytest.importorskip("matplotlib")
    rec = write_record(tmp_path / "r.csv")
    no_fit(monkeypatch)
    assert cli.main(["fit", str(rec), "--plot", str(tmp_path / "fit.xyz")]) == 2
    assert "cannot write .xyz" in one_line(capsys) and files(tmp_path) == ["r.csv"]


# ------------------------------------------------------------------------------- 4. messages
@pytest.mark.parametrize("kind", ["binary", "latin-1", "empty", "header only", "no column", "too few rows",
                                  "time goes back", "missing", "folder"])
def test_every_message_about_a_file_names_it_in_plain_numbers(tmp_path, capsys, kind):
    rec = tmp_path / "rec.csv"
    if kind == "binary":
        rec.write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR")
    elif kind == "latin-1":
        rec.write_bytes("t_s,h_m\n0,0.2\n0.1,0.19 \xb5m\n".encode("latin-1"))
    elif kind == "empty":
        rec.write_text("")
    elif kind == "header only":
        rec.write_text("t_s,h_m\n")
    elif kind == "no column":
        rec.write_text("time,height\n0,1\n")
    elif kind == "too few rows":
        rec.write_text("t_s,h_m\n0,0.2\n0.1,0.19\n0.2,0.18\n")
    elif kind == "time goes back":
        rows = [f"{0.01 * i:.2f},{0.2 - 0.001 * i:.4f}" for i in range(40)]
        rows[32] = "0.31,0.168"
        rec.write_text("t_s,h_m\n" + "\n".join(rows) + "\n")
    elif kind == "folder":
        rec.mkdir()
    assert cli.main(["fit", str(rec)]) == 2
    line = one_line(capsys)
    assert str(rec) in line, line
    assert "np." not in line and "float64" not in line
    expect = {"binary": "binary file", "latin-1": "not UTF-8", "empty": "empty file", "header only": "no data rows",
              "no column": "no column 't_s'", "too few rows": "at least 6", "missing": "No such file",
              "time goes back": "t = 0.31 after t = 0.31", "folder": "Is a directory"}[kind]
    assert expect in line, line


def test_plain_numbers():
    assert guards.plain("got t[3]=np.float64(0.31000000000000005) >= np.int64(7)") == "got t[3]=0.31 >= 7"
    assert guards.num(np.float64(0.123456)) == "0.123"


# ------------------------------------------------------------------------------- 5. solve -> fit
@pytest.mark.slow
def test_solve_output_feeds_fit(tmp_path, capsys):
    out, js = tmp_path / "X.csv", tmp_path / "X.json"
    assert cli.main(["solve", "--alpha", "0.7", "--beta", "2", "--N", "400", "--T", "0.88", "--h-end", "0.215",
                     "--out", str(out)]) == 0
    assert cli.main(["fit", str(out), "--json", str(js)]) == 0            # hstar is taken as the loss
    res = json.loads(js.read_text())
    assert res["loss_column"] == "hstar"
    assert res["alpha"] == pytest.approx(0.7, abs=0.01)
    assert res["beta_T"] == pytest.approx(2.0, rel=0.02)                  # solve's beta is on [0, T] in s
    assert res["T"] == pytest.approx(0.88, abs=0.005) and res["h_end"] == pytest.approx(0.215, rel=0.01)
    js2 = tmp_path / "X2.json"
    assert cli.main(["fit", str(out), "--loss-col", "hstar", "--json", str(js2)]) == 0
    assert json.loads(js2.read_text())["alpha"] == res["alpha"]
    capsys.readouterr()
    assert cli.main(["fit", str(out), "--height-col", "hstar"]) == 2      # a loss taken as a height
    line = one_line(capsys)
    assert str(out) in line and "--loss-col hstar" in line


# ------------------------------------------------------------------------------- 6. cut off
def test_record_cut_at_half_without_partial_warns(tmp_path, capsys):
    rec = write_record(tmp_path / "cut.csv", cut=0.5)                   # truth T = 1, h_end = 0.2
    js = tmp_path / "fit.json"
    cli.main(["fit", str(rec), "--json", str(js)])
    err = capsys.readouterr().err
    assert "warning: the record ends at a loss of" in err and "of h_bed = 0.2 m" in err and "--partial" in err
    res = json.loads(js.read_text())
    assert len(res["warnings"]) == 1 and "--partial" in res["warnings"][0]
    assert res["T"] < 0.6                                                  # the fit itself is unchanged


@pytest.mark.slow
def test_record_cut_at_half_with_partial_no_warning(tmp_path, capsys):
    rec = write_record(tmp_path / "cut.csv", cut=0.5)
    js = tmp_path / "fit.json"
    cli.main(["fit", str(rec), "--partial", "--json", str(js)])
    assert "warning" not in capsys.readouterr().err and json.loads(js.read_text())["warnings"] == []


def test_stated_h_end_above_the_record_warns(tmp_path, capsys):
    rec = write_record(tmp_path / "r.csv", h_bed=0.2)
    cli.main(["fit", str(rec), "--h-end", "0.3", "--h-bed", "0.3"])
    assert "of the stated h_end = 0.3 m" in capsys.readouterr().err


def test_complete_record_no_warning(tmp_path, capsys):
    rec = write_record(tmp_path / "r.csv")
    js = tmp_path / "fit.json"
    assert cli.main(["fit", str(rec), "--json", str(js)]) == 0
    assert "warning" not in capsys.readouterr().err
    res = json.loads(js.read_text())
    assert res["warnings"] == [] and res["emptied"] is True and res["regime"] == "irregular flow"


# ------------------------------------------------------------------------------- 7. emptied, not blocked
def test_classify_emptied_is_never_blocked():
    assert classify(0.5) == "blocked" and classify(0.6) == "blocked"           # old calls unchanged
    assert classify(0.5, emptied=True) == "intermittent"
    assert classify(0.8, emptied=True) == "irregular flow" and classify(0.99, emptied=True) == "mass flow"
    assert classify(0.5, emptied=True, arrested=True) == "arrested"


def test_intermittent_record_that_empties_is_not_blocked(tmp_path, capsys):
    t = np.arange(0, 2.0001, 0.01)
    loss = np.where(t < 0.4, 0.08 * (t / 0.4) ** 0.7, 0.08)                    # flows, stalls 0.4-1.0 s,
    loss = np.where(t >= 1.0, 0.08 + 0.12 * np.clip((t - 1.0) / 0.6, 0, 1) ** 0.8, loss)   # restarts, empties
    loss = loss + np.random.default_rng(1).normal(0, 5e-4, t.size)
    loss[0] = 0
    rec = tmp_path / "r.csv"
    rec.write_text("t_s,h_m\n" + "\n".join(f"{a:.4f},{0.2 - b:.6f}" for a, b in zip(t, loss)) + "\n")
    js = tmp_path / "fit.json"
    assert cli.main(["fit", str(rec), "--json", str(js)]) in (0, 1)
    cap = capsys.readouterr()
    res = json.loads(js.read_text())
    assert res["alpha"] <= 0.6                                                  # would have read "blocked"
    assert "blocked" not in res["regime"] and res["regime"] == res["verdict"] == "intermittent"
    assert res["emptied"] is True and res["stalls"]
    regime = [ln for ln in cap.out.splitlines() if ln.startswith("regime")][0]
    assert "intermittent (emptied" in regime and "stall-and-restart" in regime
    assert "the loss stalls" in cap.err


# ------------------------------------------------------------------------------- 8. Ctrl-C
def test_ctrl_c_during_the_fit_one_line_exit_130(tmp_path, capsys, monkeypatch):
    rec = write_record(tmp_path / "r.csv")

    def interrupted(*a, **kw):
        raise KeyboardInterrupt
    monkeypatch.setattr(cli, "fit", interrupted)
    assert cli.main(["fit", str(rec), "--json", str(tmp_path / "fit.json")]) == 130
    line = one_line(capsys)
    assert line.startswith("fracosc fit: interrupted; no output written")
    assert "fit.json not created" in line and "no temporary file to remove" in line
    assert files(tmp_path) == ["r.csv"]


def test_ctrl_c_while_writing_removes_the_temporaries(tmp_path, capsys, monkeypatch):
    matplotlib = pytest.importorskip("matplotlib")
    import matplotlib.figure
    rec = write_record(tmp_path / "r.csv")
    old = tmp_path / "fit.json"
    old.write_text("old\n")

    def savefig_interrupted(self, fname, **kw):
        Path(fname).write_bytes(b"\x89PNG half")
        raise KeyboardInterrupt
    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", savefig_interrupted)
    assert cli.main(["fit", str(rec), "--json", str(old), "--plot", str(tmp_path / "fit.png"), "--force"]) == 130
    line = one_line(capsys)
    assert "fit.json left as it was" in line and "fit.png not created" in line
    assert "removed the temporaries .fit.json." in line and ".fit.png." in line
    assert files(tmp_path) == ["fit.json", "r.csv"] and old.read_text() == "old\n"


def test_sigint_in_a_real_process(tmp_path):
    """A real SIGINT (as Ctrl-C sends) to a fit that runs until interrupted: one line, 130."""
    rec = write_record(tmp_path / "r.csv")
    js = tmp_path / "fit.json"
    script = ("import sys, time\nimport fracosc.__main__ as m\n"
              "def fit(*a, **kw):\n    print('fitting', flush=True)\n    time.sleep(600)\n"
              "m.fit = fit\nsys.exit(m.main(sys.argv[1:]))\n")
    proc = subprocess.Popen([sys.executable, "-c", script, "fit", str(rec), "--json", str(js)], cwd=REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ, PYTHONDONTWRITEBYTECODE="1"),
                            # a test worker may ignore SIGINT, and a child inherits that: a terminal's Ctrl-C is not ignored
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        assert proc.stdout.readline() == "fitting\n"
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("fracosc fit: interrupted; no output written"), err
    assert "Traceback" not in err and files(tmp_path) == ["r.csv"]


def test_a_fit_that_does_not_describe_its_record_gives_no_regime(tmp_path):
    """A plateau in the middle of the loss (a stall) is no eq. (8) curve: the CLI reads no regime from it."""
    import json
    import subprocess
    import sys
    import numpy as np
    t = np.linspace(0.0, 1.0, 201)
    loss = np.clip(np.where(t < 0.3, t / 0.6, np.where(t < 0.7, 0.5, 0.5 + (t - 0.7) / 0.6)), 0, 1.0)
    rng = np.random.default_rng(0)
    path = tmp_path / "plateau.csv"
    np.savetxt(path, np.column_stack([t, loss + 1e-4 * rng.standard_normal(t.size)]), delimiter=",",
               header="t_s,hstar", comments="")
    proc = subprocess.run([sys.executable, "-m", "fracosc", "fit", str(path), "--json", str(tmp_path / "f.json")],
                          capture_output=True, text=True)
    assert "regime      none: eq. (8) does not describe these data" in proc.stdout, proc.stdout + proc.stderr
    assert json.loads((tmp_path / "f.json").read_text())["regime"] is None
