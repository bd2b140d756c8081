"""analysis/sweep/snapshots.py on SYNTHETIC snapshots.npz files written here, with the
layout of yade_scripts/silo.py's Snapshots.arrays(): the chooser, the figures, the profile
numbers, the clear messages for missing or malformed files, and the `python3 -m analysis` hook."""
import json
import re

import matplotlib.image
import numpy as np
import pytest

from analysis.sweep import snapshots
from analysis.core.records import RecordError

GEOMETRY = np.array([0.0425, 0.073, 0.1, 0.399])    # outlet, section, hopper height, total (m)
R = 0.0035                                           # sphere radius (m)


def packed_bed(z_lo, z_hi, speed, geometry=GEOMETRY):
    """(n, 6) rows x, y, z, r, speed, v_z of a hexagonal layer of spheres inside the walls of
    the y = 0 plane between heights z_lo and z_hi (m), all moving down at `speed` (m/s)."""
    rows, k = [], 0
    for z in np.arange(z_lo + R, z_hi, np.sqrt(3) * R):
        w = snapshots.wall_x(z, geometry) - R
        x0 = -w + (R if k % 2 else 0.0)
        rows += [(x, 0.0, z, R, speed, -speed) for x in np.arange(x0, w + 1e-12, 2 * R)]
        k += 1
    return np.array(rows, np.float32).reshape(-1, 6)


def arch(speed=0.0):
    """A dome of spheres spanning the outlet (x from -outlet/2 to +outlet/2, crown at 2 cm)."""
    x = np.linspace(-0.021, 0.021, 7)
    z = 0.004 + 0.016 * (1 - (x / 0.021) ** 2)
    return np.array([(xi, 0.0, zi, R, speed, 0.0) for xi, zi in zip(x, z)], np.float32)


def profile(kind):
    """v_z (m/s) in 8 bins at 2 heights: 'flat' (mass flow), 'peaked' (funnel), 'empty' (NaN)."""
    if kind == "flat":
        vz = np.full((2, 8), -0.10)
    elif kind == "peaked":
        vz = np.array([[-0.001, -0.01, -0.05, -0.20, -0.20, -0.05, -0.01, -0.001]] * 2)
    else:
        vz = np.full((2, 8), np.nan)
    count = np.where(np.isnan(vz), 0, 12).astype(np.int32)
    return vz, count


def write_snapshots(path, frames, kind="flat", drop=()):
    """A synthetic snapshots.npz: frames = [(name, t_s, fraction, (n, 6) array)]; keys in `drop` left out."""
    vz, count = profile(kind)
    arrays = {"frame_names": np.array([f[0] for f in frames]), "frame_t_s": np.array([f[1] for f in frames]),
              "frame_fraction": np.array([f[2] for f in frames]),
              "columns": np.array(["x_m", "y_m", "z_m", "r_m", "speed_m_s", "vz_m_s"]),
              "slice_half_m": np.array(R), "hopper": np.array("pyramid"), "geometry_m": GEOMETRY,
              "profile_z_m": np.array([0.11, 0.14]), "profile_x_edges_m": np.linspace(-0.0365, 0.0365, 9),
              "profile_t_s": np.array([0.5, 0.51, 0.52, 0.53, 0.54]), "profile_vz_m_s": vz, "profile_count": count}
    for k, f in enumerate(frames):
        arrays[f"frame{k}"] = f[3]
    for key in drop:
        arrays.pop(key)
    np.savez_compressed(path, **arrays)
    return path


FLOWING = [("opened", 0.0, 0.0, packed_bed(0, 0.2, 0.0)), ("25 % discharged", 0.5, 0.25, packed_bed(0, 0.16, 0.1)),
           ("50 % discharged", 1.0, 0.5, packed_bed(0, 0.11, 0.1)), ("75 % discharged", 1.5, 0.75, packed_bed(0, 0.06, 0.1)),
           ("end", 2.0, 1.0, packed_bed(-0.05, -0.02, 1.0))]
ARCHED = [("opened", 0.0, 0.0, packed_bed(0, 0.2, 0.0)),
          ("end", 3.0, 0.02, np.vstack([arch(), packed_bed(0.025, 0.19, 0.0)]))]


def make_case(root, name, cstar, seed, outcome, K=None, frames=FLOWING, kind="flat", npz=True, drop=()):
    """A case folder with a complete meta.json and (unless npz is False) a snapshots.npz."""
    case = root / name
    case.mkdir(parents=True)
    blocked = outcome in ("arched", "blocked")
    meta = {"cstar": cstar, "seed": seed, "h_bed_m": 0.2, "T_d_s": None if blocked else 2.0, "blocked": blocked,
            "sim_end_s": 3.0, "yade_version": "synthetic", "git_commit": "none", "status": "complete",
            "outcome": outcome, "synthetic": True}
    if K is not None:
        meta["inputs"] = {"capillary": {"force_factor": K}}
    (case / "meta.json").write_text(json.dumps(meta))
    if npz:
        write_snapshots(case / "snapshots.npz", frames, kind, drop)
    return case


@pytest.fixture
def campaign(tmp_path):
    """A transition-like folder with decoys for every rule of pick_cases."""
    root = tmp_path / "transition"
    make_case(root, "K1-c0.00-s2", 0.0, 2, "empty")
    make_case(root, "K1-c0.00-s1", 0.0, 1, "empty")
    make_case(root, "K1-c0.50-s1", 0.5, 1, "empty", K=1)
    make_case(root, "K10-c0.75-s1", 0.75, 1, "empty-with-residue", K=10)
    make_case(root, "K1-c0.85-s1", 0.85, 1, "empty-with-residue", K=1)
    make_case(root, "K10-c0.85-s1", 0.85, 1, "arched", K=10, frames=ARCHED)
    make_case(root, "K1-c1.00-s2", 1.0, 2, "arched", K=1, frames=ARCHED)
    make_case(root, "K1-c1.00-s1", 1.0, 1, "arched", K=1, frames=ARCHED)
    return root


def test_pick_cases_follows_the_rules(campaign):
    picks, notes = snapshots.pick_cases(campaign)
    assert picks["dry"].name == "K1-c0.00-s1"            # c* 0, lowest seed
    assert picks["residue"].name == "K10-c0.75-s1"       # lowest c* with a residue, whatever K
    assert picks["arched"].name == "K1-c1.00-s1"         # lowest K, then c*, then seed
    assert picks["arched"].K == 1 and picks["dry"].K is None
    assert notes == []


def test_pick_cases_says_what_is_missing(tmp_path):
    root = tmp_path / "only-dry"
    make_case(root, "K1-c0.00-s1", 0.0, 1, "empty")
    make_case(root, "cstar-1", 1.0, 1, "blocked")
    (root / "broken").mkdir()
    (root / "broken" / "meta.json").write_text("{not json")
    picks, notes = snapshots.pick_cases(root)
    assert picks["dry"].name == "K1-c0.00-s1" and picks["residue"] is None and picks["arched"] is None
    assert any(n.startswith("residue row missing: no case with outcome 'empty-with-residue'") for n in notes)
    assert any(n.startswith("arched row missing") for n in notes)
    assert any(n.startswith("skipped broken:") and "not valid JSON" in n for n in notes)
    assert any(n.startswith("not used: 1 case(s) with the older outcome 'blocked'") and "cstar-1" in n for n in notes)
    picks, notes = snapshots.pick_cases(tmp_path / "nowhere")
    assert set(picks.values()) == {None} and "no such folder" in notes[0]


@pytest.mark.slow
def test_figures_from_synthetic_files(campaign, tmp_path):
    plan = snapshots.prepare(campaign)
    assert plan.problems == [] and set(plan.snaps) == {"dry", "residue", "arched"}
    written = snapshots.draw(plan, tmp_path / "figs")
    assert [p.name for p in written] == ["fig_snapshots.png", "fig_velocity_profile.png"]
    image = matplotlib.image.imread(written[0])
    # three rows of tall slices and five frame columns: a portrait-ish figure, many colours
    assert image.shape[0] > 1000 and image.shape[1] > 800
    assert len(np.unique(image[..., :3].reshape(-1, 3), axis=0)) > 50
    # the same inputs give the same bytes; other positions give other bytes
    first = [p.read_bytes() for p in written]
    assert [p.read_bytes() for p in snapshots.draw(plan, tmp_path / "figs")] == first
    plan.snaps["arched"]["frames"][-1] = ("end", 3.0, 0.02, packed_bed(0.025, 0.19, 0.0))   # no arch
    assert snapshots.draw(plan, tmp_path / "figs")[0].read_bytes() != first[0]


def test_the_arch_panel_shows_spheres_over_the_outlet(tmp_path):
    """The arched row's end panel is drawn from the saved positions: circles at true radius."""
    snap = snapshots.load_snapshots(write_snapshots(tmp_path / "a.npz", ARCHED))
    name, t, fraction, end = snap["frames"][-1]
    assert name == "end" and np.allclose(end[:7, 3], R)
    over = end[(np.abs(end[:, 0]) < GEOMETRY[0] / 2) & (end[:, 2] < 0.03)]
    assert len(over) >= 7                          # the dome spans the outlet
    out = snapshots.snapshot_figure([("arched", snap)], tmp_path / "arched.png")[0]
    img = matplotlib.image.imread(out)[..., :3]
    # speed 0 -> the darkest colour of viridis (about 0.27, 0.00, 0.33) is in the picture
    dark = np.all(np.abs(img - np.array([0.267, 0.005, 0.329])) < 0.05, axis=-1)
    assert dark.sum() > 500


def test_profile_numbers_tell_mass_flow_from_funnel(tmp_path):
    flat = snapshots.load_snapshots(write_snapshots(tmp_path / "flat.npz", FLOWING, "flat"))
    peaked = snapshots.load_snapshots(write_snapshots(tmp_path / "peaked.npz", FLOWING, "peaked"))
    empty = snapshots.load_snapshots(write_snapshots(tmp_path / "empty.npz", FLOWING, "empty"))
    f, p, e = (snapshots.profile_numbers(s)[0] for s in (flat, peaked, empty))
    assert f["ratio"] == pytest.approx(1.0) and f["mean_m_s"] == pytest.approx(-0.10)
    assert f["verdict"].startswith("mass flow")
    assert p["ratio"] == pytest.approx(0.20 / 0.001) and p["verdict"].startswith("funnel flow")
    assert p["mean_m_s"] == pytest.approx(np.mean(profile("peaked")[0][0]))
    assert e["ratio"] is None and np.isnan(e["mean_m_s"]) and e["verdict"].startswith("no sphere")
    out = snapshots.velocity_profile_figure(tmp_path, tmp_path / "vp.png", snap=peaked)[0]
    assert matplotlib.image.imread(out).shape[1] > 600


def test_section_names_the_cases_and_the_numbers(campaign):
    plan = snapshots.prepare(campaign)
    text = snapshots.section(plan, ["figures/fig_snapshots.png"])
    assert "| dry | dry: c* = 0, lowest seed | K1-c0.00-s1 (c* = 0, seed 1, empty) |" in text
    assert "K10-c0.75-s1 (c* = 0.75, K = 10, seed 1, empty-with-residue)" in text
    assert "K1-c1.00-s1 (c* = 1, K = 1, seed 1, arched) | opened (0.00 s), end (3.00 s) |" in text
    row = next(l for l in text.splitlines() if l.startswith("| 0.11 |"))
    assert row.count("-0.100 (12)") == 8 and "| -0.100 | 1.00 | mass flow" in row


def test_missing_file_gives_one_clear_line(tmp_path):
    with pytest.raises(RecordError, match=r"^\S*nowhere[/\\]snapshots.npz: missing \(silo.py writes") as err:
        snapshots.load_snapshots(tmp_path / "nowhere" / "snapshots.npz")
    assert "\n" not in str(err.value)


def test_missing_key_or_garbage_gives_one_clear_line(tmp_path):
    with pytest.raises(RecordError, match=r"snapshots.npz: missing key\(s\) profile_vz_m_s$"):
        snapshots.load_snapshots(write_snapshots(tmp_path / "snapshots.npz", FLOWING, drop=["profile_vz_m_s"]))
    with pytest.raises(RecordError, match=r"b.npz: missing key\(s\) frame4$"):
        snapshots.load_snapshots(write_snapshots(tmp_path / "b.npz", FLOWING, drop=["frame4"]))
    bad = tmp_path / "c.npz"
    bad.write_text("not a zip")
    with pytest.raises(RecordError, match=r"c.npz: not a readable .npz"):
        snapshots.load_snapshots(bad)
    frames = [("opened", 0.0, 0.0, np.zeros((3, 5), np.float32))]
    with pytest.raises(RecordError, match=r"frame0 has shape \(3, 5\), expected \(n, 6\)"):
        snapshots.load_snapshots(write_snapshots(tmp_path / "d.npz", frames))


def test_a_chosen_case_without_file_is_a_problem_not_a_crash(tmp_path):
    root = tmp_path / "t"
    make_case(root, "K1-c0.00-s1", 0.0, 1, "empty", npz=False)
    make_case(root, "K1-c1.00-s1", 1.0, 1, "arched", K=1, frames=ARCHED)
    plan = snapshots.prepare(root)
    assert [c for c, _ in plan.problems] == ["K1-c0.00-s1"]
    assert "snapshots (dry row):" in plan.problems[0][1] and "snapshots.npz: missing" in plan.problems[0][1]
    written = snapshots.draw(plan, tmp_path / "figs")
    assert [p.name for p in written] == ["fig_snapshots.png"]        # no dry snapshots: no profile
    text = snapshots.section(plan)
    assert "| residue | " in text and "**missing**" in text and "K1-c0.00-s1: snapshots (dry row)" in text


# ----------------------------------------------------------------------------- the hook
@pytest.mark.slow
def test_analysis_main_draws_and_reports_snapshots(campaign, tmp_path, monkeypatch, capsys):
    from conftest import DATA, run_analysis
    code, res, figs = run_analysis(tmp_path, DATA, monkeypatch, extra=["--snapshots", str(campaign)])
    assert code == 0, capsys.readouterr().err
    assert (figs / "fig_snapshots.png").is_file() and (figs / "fig_velocity_profile.png").is_file()
    report = (res / "dem" / "report.md").read_text()
    assert "## 7c. Snapshots" in report and "K1-c1.00-s1 (c* = 1, K = 1, seed 1, arched)" in report
    assert re.search(r"\| 0\.14 \| (-0\.100 \(12\) \| ){8}-0\.100 \| 1\.00 \| mass flow", report)


@pytest.mark.slow
def test_analysis_main_strict_and_lenient_on_a_missing_file(tmp_path, monkeypatch, capsys):
    from conftest import DATA, run_analysis
    root = tmp_path / "t"
    make_case(root, "K1-c0.00-s1", 0.0, 1, "empty", npz=False)
    code, res, figs = run_analysis(tmp_path, DATA, monkeypatch, extra=["--snapshots", str(root)])
    err = capsys.readouterr().err
    assert code == 1 and not (res / "report.md").exists()
    assert re.search(r"analysis: ERROR K1-c0.00-s1: snapshots \(dry row\): \S+snapshots.npz: missing", err)
    assert "Traceback" not in err
    code, res, figs = run_analysis(tmp_path, DATA, monkeypatch, extra=["--snapshots", str(root), "--lenient"])
    assert code == 0 and "K1-c0.00-s1: snapshots (dry row)" in (res / "report.md").read_text()
    code, *_ = run_analysis(tmp_path, DATA, monkeypatch, extra=["--snapshots", str(tmp_path / "nowhere")])
    assert code == 2 and "--snapshots" in capsys.readouterr().err


@pytest.mark.slow
def test_analysis_main_without_a_snapshot_folder(tmp_path, monkeypatch):
    """The default <results>/transition absent: no snapshot figure, the section says so."""
    from conftest import DATA, run_analysis
    code, res, figs = run_analysis(tmp_path, DATA, monkeypatch)
    assert code == 0 and not (figs / "fig_snapshots.png").exists()
    report = (res / "dem" / "report.md").read_text()
    assert "## 7c. Snapshots" in report and "transition: no such folder" in report


def test_a_missing_regime_is_taken_from_a_fallback_folder(tmp_path):
    root, extra = tmp_path / "transition", tmp_path / "snapshot-cases"
    make_case(root, "K1-c0.00-s1", 0.0, 1, "empty")
    make_case(extra, "HA10-c0.80-s1", 0.8, 1, "empty-with-residue", K=10)
    make_case(extra, "HA10-c0.00-s9", 0.0, 9, "empty")                 # dry is already in root
    picks, notes = snapshots.pick_cases(root, fallback_dirs=[tmp_path / "nowhere", extra])
    assert picks["dry"].name == "K1-c0.00-s1" and picks["residue"].name == "HA10-c0.80-s1"
    assert any(n.startswith("residue row from") and "HA10-c0.80-s1" in n for n in notes)
    assert not any(n.startswith("residue row missing") for n in notes)
    assert any(n.startswith("arched row missing") for n in notes)
