"""See the silo: slice snapshots of three regimes and the dry velocity profile.

Every case that yade_scripts/silo.py runs writes `<case>/snapshots.npz` (np.load-able):

* `frame_names`, `frame_t_s` (s from the opening), `frame_fraction` (mass discharged, -);
* `frame0` ... `frameK`: float32 arrays (n, 6) with `columns` = x_m, y_m, z_m, r_m,
  speed_m_s, vz_m_s of the spheres whose centre is within `slice_half_m` (d63/2) of the
  plane y = 0 (also those fallen below the outlet plane z = 0, down to -0.06 m);
* `hopper` ('pyramid' or 'wedge'), `geometry_m` = outlet width, section width, hopper
  height, total height (m; z = 0 is the outlet plane);
* `profile_z_m` (2 heights, m), `profile_x_edges_m` (bin edges across the section, m),
  `profile_t_s` (the record frames averaged, s), `profile_vz_m_s` (mean vertical velocity
  per height and bin, m/s, NaN where no sphere was seen), `profile_count` (spheres seen).

`pick_cases` chooses one case per regime from a results folder (`prepare` adds the loading
and the messages), `snapshot_figure` draws the slices, `velocity_profile_figure` the dry
profile, `section` the report's "Snapshots" section. A missing or malformed snapshots.npz
raises `RecordError` naming the file (one line, no traceback).
"""
import math
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import PatchCollection  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402

from ..core.figure import save_figure  # noqa: E402
from ..core.text import FIXED, num  # noqa: E402
from ..core.records import RecordError, force_factor, meta_outcome, read_meta  # noqa: E402

FILE = "snapshots.npz"
#: the figures draw() makes (PNG only)
FIGURE_NAMES = ("fig_snapshots.png", "fig_velocity_profile.png")
COLUMNS = ("x_m", "y_m", "z_m", "r_m", "speed_m_s", "vz_m_s")
KEYS = ("frame_names", "frame_t_s", "frame_fraction", "columns", "hopper", "geometry_m",
        "profile_z_m", "profile_x_edges_m", "profile_t_s", "profile_vz_m_s", "profile_count")
#: the three rows of the snapshot figure: (key, how the case is chosen)
REGIMES = (("dry", "dry: c* = 0, lowest seed"),
           ("residue", "wall residue: lowest c* whose outcome is 'empty-with-residue' (then lowest K, seed)"),
           ("arched", "arched: first 'arched' case by lowest K, then c*, then seed"))
#: mass flow when the spheres by the walls move down at least this fraction of the centre's
#: speed (the wall/centre velocity ratio, 'mass flow index'; 0.3 is the usual threshold of the
#: DEM hopper literature, a convention, settable here)
MASS_FLOW_INDEX = 0.3
Z_BELOW = 0.06          # the slices show spheres down to this far below the outlet (m), as silo.py
DPI = 150


@dataclass
class Case:
    """A case folder and what the chooser needs from its meta.json (K: bridge force factor,
    None for a dry case)."""
    name: str
    path: Path
    cstar: float
    seed: int
    outcome: str
    K: float = None

    def label(self):
        k = "" if self.K is None else f", K = {self.K:g}"
        return f"{self.name} (c* = {self.cstar:g}{k}, seed {self.seed}, {self.outcome})"


@dataclass
class Plan:
    """What `prepare` found: the chosen case (or None) and its snapshots per regime, notes for
    the report (regimes with no case, skipped folders), and data problems (a chosen case whose
    snapshots.npz is missing or malformed: errors of a strict run)."""
    folder: Path
    cases: dict = field(default_factory=dict)
    snaps: dict = field(default_factory=dict)
    notes: list = field(default_factory=list)
    problems: list = field(default_factory=list)


# ----------------------------------------------------------------------------- reading
def read_cases(results_dir):
    """Every case folder (a meta.json) under `results_dir`: ([Case], {folder name: why skipped})."""
    cases, skipped = [], {}
    for path in sorted(p for p in Path(results_dir).iterdir() if p.is_dir()):
        if not (path / "meta.json").exists():
            continue
        try:
            meta = read_meta(path / "meta.json")
        except RecordError as err:
            skipped[path.name] = str(err)
            continue
        cases.append(Case(path.name, path, float(meta["cstar"]), meta["seed"],
                          meta_outcome(path / "meta.json", meta), force_factor(meta)))
    return cases, skipped


def _seed_key(seed):
    return (0, seed, "") if isinstance(seed, (int, float)) and not isinstance(seed, bool) else (1, 0, str(seed))


def pick_cases(results_dir, fallback_dirs=()):
    """One case per regime of REGIMES from the case folders under `results_dir`:
    ({'dry' | 'residue' | 'arched': Case or None}, [plain messages: what is missing or skipped]).
    A regime with no case there is taken from the first of `fallback_dirs` that has one (e.g.
    results/snapshot-cases: a case run only to be seen), and the messages say so."""
    results_dir = Path(results_dir)
    if not results_dir.is_dir():
        return {key: None for key, _ in REGIMES}, [f"{results_dir}: no such folder, so no snapshot case"]
    picks, notes = _pick(results_dir)
    for folder in fallback_dirs:
        if not Path(folder).is_dir() or all(picks.values()):
            continue
        more, _ = _pick(Path(folder))
        for key, case in more.items():
            if picks[key] is None and case is not None:
                picks[key] = case
                notes = [n for n in notes if not n.startswith(f"{key} row missing")]
                notes.append(f"{key} row from {folder}: {case.name} (no such case in {results_dir})")
    return picks, notes


def _pick(results_dir):
    cases, skipped = read_cases(results_dir)
    k = lambda c: -1.0 if c.K is None else c.K  # noqa: E731
    dry = sorted((c for c in cases if c.cstar == 0), key=lambda c: (_seed_key(c.seed), c.name))
    residue = sorted((c for c in cases if c.outcome == "empty-with-residue"),
                     key=lambda c: (c.cstar, k(c), _seed_key(c.seed), c.name))
    arched = sorted((c for c in cases if c.outcome == "arched"),
                    key=lambda c: (k(c), c.cstar, _seed_key(c.seed), c.name))
    picks = {"dry": dry[0] if dry else None, "residue": residue[0] if residue else None,
             "arched": arched[0] if arched else None}
    notes = []
    what = {"dry": "no dry (c* = 0) case", "residue": "no case with outcome 'empty-with-residue'",
            "arched": "no case with outcome 'arched'"}
    for key, _ in REGIMES:
        if picks[key] is None:
            notes.append(f"{key} row missing: {what[key]} among the {len(cases)} accepted case(s) in {results_dir}")
    old = [c.name for c in cases if c.outcome == "blocked"]
    if old:
        notes.append(f"not used: {len(old)} case(s) with the older outcome 'blocked' (arch and wall residue "
                     f"not told apart): {', '.join(old)}")
    notes += [f"skipped {name}: {why}" for name, why in sorted(skipped.items())]
    return picks, notes


def load_snapshots(path):
    """Read and check a snapshots.npz (the layout of the module docstring); return a dict of
    arrays with 'frames' = [(name, t_s, fraction, (n, 6) array)]. Raise RecordError naming
    the file for a missing file, a file that is not an .npz, a missing key or a bad shape."""
    path = Path(path)
    if not path.is_file():
        raise RecordError(f"{path}: missing (silo.py writes {FILE} beside every record since commit d60637d; "
                          "older records have none)")
    try:
        with np.load(path, allow_pickle=False) as npz:
            data = {name: npz[name] for name in npz.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as err:
        raise RecordError(f"{path}: not a readable .npz ({err})") from None
    missing = [key for key in KEYS if key not in data]
    names = [str(n) for n in np.atleast_1d(data.get("frame_names", []))]
    missing += [f"frame{i}" for i in range(len(names)) if f"frame{i}" not in data]
    if missing:
        raise RecordError(f"{path}: missing key(s) {', '.join(missing)}")
    if tuple(str(c) for c in data["columns"]) != COLUMNS:
        raise RecordError(f"{path}: columns {list(map(str, data['columns']))}, expected {list(COLUMNS)}")
    t, fr = np.atleast_1d(data["frame_t_s"]), np.atleast_1d(data["frame_fraction"])
    if len(t) != len(names) or len(fr) != len(names) or not names:
        raise RecordError(f"{path}: {len(names)} frame name(s) but {len(t)} time(s) and {len(fr)} fraction(s)")
    frames = []
    for i, name in enumerate(names):
        a = np.asarray(data[f"frame{i}"], float)
        if a.ndim != 2 or a.shape[1] != len(COLUMNS):
            raise RecordError(f"{path}: frame{i} has shape {a.shape}, expected (n, {len(COLUMNS)})")
        frames.append((name, float(t[i]), float(fr[i]), a))
    if np.shape(data["geometry_m"]) != (4,):
        raise RecordError(f"{path}: geometry_m has shape {np.shape(data['geometry_m'])}, expected (4,)")
    nz, nb = len(np.atleast_1d(data["profile_z_m"])), len(np.atleast_1d(data["profile_x_edges_m"])) - 1
    for key in ("profile_vz_m_s", "profile_count"):
        if np.shape(data[key]) != (nz, nb):
            raise RecordError(f"{path}: {key} has shape {np.shape(data[key])}, expected ({nz}, {nb}) "
                              "(heights x bins)")
    data["frames"] = frames
    data["hopper"] = str(data["hopper"])
    return data


def prepare(results_dir, fallback_dirs=()):
    """Choose the cases (pick_cases) and load their snapshots; a chosen case with a missing or
    malformed file becomes a problem (case, one-line reason) and its row stays empty."""
    plan = Plan(Path(results_dir))
    plan.cases, plan.notes = pick_cases(results_dir, fallback_dirs)
    for key, _ in REGIMES:
        case = plan.cases[key]
        if case is None:
            continue
        try:
            plan.snaps[key] = load_snapshots(case.path / FILE)
        except RecordError as err:
            plan.problems.append((case.name, f"snapshots ({key} row): {err}"))
    return plan


# ----------------------------------------------------------------------------- geometry
def wall_x(z, geometry):
    """Half width (m) of the silo in the plane y = 0 at height z (m) above the outlet, from
    geometry_m = (outlet, section, hopper height, total height): the x walls converge
    linearly in the hopper for both hopper forms (silo.half_widths)."""
    outlet, section, h_hopper, _ = geometry
    s = np.clip(np.asarray(z, float) / h_hopper, 0.0, 1.0)
    return 0.5 * outlet + 0.5 * (section - outlet) * s


def _draw_walls(ax, geometry, z_top):
    outlet, section, h_hopper, total = geometry
    z = np.array([0.0, h_hopper, max(min(z_top, total), h_hopper)])
    for side in (-1, 1):
        ax.plot(side * wall_x(z, geometry), z, color="k", lw=1.2, solid_capstyle="butt", zorder=3)
    ax.plot([-0.5 * outlet, 0.5 * outlet], [0, 0], color="0.5", lw=0.6, ls=":", zorder=3)


# ----------------------------------------------------------------------------- figures
def _save_png(fig, out_png):
    """Write a PNG atomically (save_figure; fixed bytes for fixed inputs: PNG has no date); [path]."""
    out_png = Path(out_png)
    return save_figure(fig, out_png.parent, out_png.stem, exts=("png",), dpi=DPI, png_metadata={"Software": None})


def _column_names(rows):
    """Frame names across the rows in their order, 'end' last (an arched row may lack the middle ones)."""
    names = []
    for _, snap in rows:
        for name, *_ in (snap or {}).get("frames", []):
            if name not in names:
                names.append(name)
    if "end" in names:
        names.remove("end")
        names.append("end")
    return names or ["opened", "end"]


def snapshot_figure(rows, out_png):
    """Draw the slice snapshots: one row per (label, snapshots dict or None) of `rows`, one
    column per saved frame; spheres as circles at their true radius coloured by speed (m/s,
    one colour bar), the walls in black, equal aspect. A None row carries its label as a note
    (a regime with no case). Return [out_png]."""
    columns = _column_names(rows)
    snaps = [s for _, s in rows if s]
    geometry = snaps[0]["geometry_m"] if snaps else np.array([0.0425, 0.073, 0.1, 0.399])
    section = float(np.max([s["geometry_m"][1] for s in snaps])) if snaps else geometry[1]
    top = [float(np.max(a[:, 2] + a[:, 3])) for s in snaps for *_, a in s["frames"] if len(a)]
    z_top = min(max(top + [geometry[2]]) + 0.01, float(geometry[3]))
    # the colour scale of the spheres still in the silo (the free fall below the outlet is
    # faster and saturates: extend='max')
    speeds = np.concatenate([a[a[:, 2] > 0, 4] for s in snaps for *_, a in s["frames"]] + [np.zeros(1)])
    vmax = max(float(np.percentile(speeds, 99)), 1e-3)
    norm = matplotlib.colors.Normalize(0.0, vmax)
    cmap = plt.get_cmap("viridis")
    width = 0.5 * section + 0.006
    panel_w = 1.5
    panel_h = panel_w * (z_top + Z_BELOW) / (2 * width)
    heights = [1.0 if s else 0.12 for _, s in rows]     # a row with no case: one line of text
    last = max([i for i, (_, s) in enumerate(rows) if s], default=len(rows) - 1)   # carries the x axis
    fig, axes = plt.subplots(len(rows), len(columns), squeeze=False, layout="constrained",
                             gridspec_kw={"height_ratios": heights},
                             figsize=(panel_w * len(columns) + 1.0, panel_h * sum(heights) + 0.8))
    for i, (label, snap) in enumerate(rows):
        frames = {name: (t, fr, a) for name, t, fr, a in (snap or {}).get("frames", [])}
        for j, name in enumerate(columns):
            ax = axes[i, j]
            ax.set_aspect("equal")
            ax.set_xlim(-width, width)
            ax.set_ylim(-Z_BELOW, z_top)
            ax.tick_params(labelsize=6)
            ax.xaxis.set_major_locator(matplotlib.ticker.MaxNLocator(3, symmetric=True))
            if j:
                ax.set_yticklabels([])
            if i != last:
                ax.set_xticklabels([])
            else:
                ax.set_xlabel("x (m)", fontsize=7)
            if snap is None:          # a regime with no case: its label, across the row
                ax.set_axis_off()
                if j == 0:
                    ax.text(0.0, 0.5, label, transform=ax.transAxes, fontsize=8, va="center",
                            ha="left", color="0.2", in_layout=False)
                continue
            _draw_walls(ax, snap["geometry_m"], z_top)
            if name not in frames:
                ax.text(0.5, 0.5, "not reached", transform=ax.transAxes, ha="center", va="center",
                        fontsize=7, color="0.4")
                continue
            t, fraction, a = frames[name]
            patches = PatchCollection([Circle((x, z), r) for x, z, r in zip(a[:, 0], a[:, 2], a[:, 3])],
                                      cmap=cmap, norm=norm, edgecolor="0.15", linewidth=0.15, zorder=2)
            patches.set_array(a[:, 4])
            ax.add_collection(patches)
            ax.set_title(f"{name}\nt = {t:.2f} s, {100 * fraction:.0f} % out", fontsize=7)
        if snap is not None:
            axes[i, 0].set_ylabel(label + "\nz above the outlet (m)", fontsize=7)
    sm = matplotlib.cm.ScalarMappable(norm=norm, cmap=cmap)
    bar = fig.colorbar(sm, ax=axes.ravel().tolist(), shrink=0.4, aspect=30, pad=0.01, extend="max")
    bar.set_label("sphere speed (m/s); the free fall below the outlet is faster", fontsize=7)
    bar.ax.tick_params(labelsize=7)
    fig.suptitle("Vertical slices |y| < d63/2 through the silo's axis (spheres at their true radius; "
                 "walls black, outlet plane dotted)", fontsize=8)
    return _save_png(fig, out_png)


def profile_numbers(snap):
    """The velocity-profile numbers of a snapshots dict: a list (one per height) of dicts with
    z_m, x_m (bin centres), vz_m_s (mean v_z per bin, NaN where empty), count, mean_m_s (all
    spheres seen at that height), centre_m_s (two middle bins), wall_m_s (the two outer bins),
    ratio (centre/wall of the downward speeds, None when undefined) and verdict (plain words)."""
    edges = np.asarray(snap["profile_x_edges_m"], float)
    x = 0.5 * (edges[:-1] + edges[1:])
    out = []
    for k, z in enumerate(np.atleast_1d(snap["profile_z_m"])):
        vz = np.asarray(snap["profile_vz_m_s"][k], float)
        count = np.asarray(snap["profile_count"][k], int)
        n = len(vz)
        seen = count.sum()
        mean = float(np.nansum(vz * count) / seen) if seen else math.nan
        centre = _nanmean(vz[[n // 2 - 1, n // 2]] if n > 1 else vz)
        wall = _nanmean(vz[[0, n - 1]])
        ratio = None if math.isnan(centre) or math.isnan(wall) or wall >= 0 else centre / wall
        out.append({"z_m": float(z), "x_m": x, "vz_m_s": vz, "count": count, "mean_m_s": mean,
                    "centre_m_s": centre, "wall_m_s": wall, "ratio": ratio,
                    "verdict": _verdict(centre, wall)})
    return out


def _nanmean(values):
    values = np.asarray(values, float)
    return float(np.nanmean(values)) if np.isfinite(values).any() else math.nan


def _verdict(centre, wall):
    """Mass flow / funnel flow from the downward speeds at the centre and at the walls (m/s)."""
    if math.isnan(centre) or math.isnan(wall):
        return "no sphere at this height during the window"
    if -centre < 1e-3:
        return "no downward flow at the centre"
    mfi = max(-wall, 0.0) / -centre
    if mfi >= MASS_FLOW_INDEX:
        return f"mass flow (wall/centre = {mfi:.2f} >= {MASS_FLOW_INDEX:g}: the spheres by the walls move)"
    return f"funnel flow (wall/centre = {mfi:.2f} < {MASS_FLOW_INDEX:g}: the walls' layer lags or stands)"


def velocity_profile_figure(case_dir, out_png, snap=None):
    """Draw the dry case's vertical-velocity profile: downward speed -v_z (m/s) across x at the
    two heights, averaged over the record frames profile_t_s, with the mean of every sphere
    seen at each height dashed and the verdict in the caption. `snap`: the loaded snapshots
    (else read from case_dir/snapshots.npz). Return [out_png]."""
    case_dir = Path(case_dir)
    snap = load_snapshots(case_dir / FILE) if snap is None else snap
    numbers = profile_numbers(snap)
    fig, ax = plt.subplots(figsize=(6, 4))
    colors = ("tab:blue", "tab:orange", "tab:green", "tab:red")
    for k, p in enumerate(numbers):
        c = colors[k % len(colors)]
        ax.plot(p["x_m"], -p["vz_m_s"], "o-", color=c, label=f"z = {p['z_m']:.2f} m ({p['count'].sum()} sphere samples)")
        if not math.isnan(p["mean_m_s"]):
            ax.axhline(-p["mean_m_s"], color=c, ls="--", lw=0.8, label=f"mean at z = {p['z_m']:.2f} m: "
                                                                       f"{-p['mean_m_s']:.3f} m/s")
    half = 0.5 * float(snap["geometry_m"][1])
    for side in (-1, 1):
        ax.axvline(side * half, color="k", lw=1.2)
    ax.axhline(0, color="0.6", lw=0.5)
    ax.set_xlim(-1.08 * half, 1.08 * half)
    ax.set_xlabel("x across the section (m; walls at the black lines)")
    ax.set_ylabel("downward speed -v_z (m/s)")
    t = np.atleast_1d(snap["profile_t_s"])
    window = f"t = {t.min():.2f}-{t.max():.2f} s ({len(t)} record frames)" if len(t) else "never (25 % not reached)"
    ax.set_title(f"Vertical velocity across the section: {case_dir.name}\naveraged over {window}", fontsize=9)
    caption = "\n".join(f"z = {p['z_m']:.2f} m: " + (f"centre/wall = {p['ratio']:.2f}, " if p["ratio"] else "")
                        + p["verdict"] for p in numbers)
    ax.text(0.0, -0.2, caption, transform=ax.transAxes, fontsize=7, va="top", ha="left")
    if any(np.isfinite(p["vz_m_s"]).any() for p in numbers):
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    else:
        ax.text(0.5, 0.5, "no sphere at these heights during the window", transform=ax.transAxes,
                ha="center", va="center", fontsize=9, color="0.3")
    return _save_png(fig, out_png)


def draw(plan, figures_dir):
    """Both figures of a Plan into figures_dir: fig_snapshots.png when at least one row has
    snapshots, fig_velocity_profile.png when the dry case has; return the paths written."""
    figures_dir = Path(figures_dir)
    if not plan.snaps:
        return []
    rows = []
    for key, rule in REGIMES:
        case = plan.cases.get(key)
        if case is None:
            rows.append((f"{key}: no case\n({rule})", None))
        elif key not in plan.snaps:
            rows.append((f"{key}: {case.name}\n{FILE} missing or unreadable", None))
        else:
            rows.append((f"{key}: {case.name}\nc* = {case.cstar:g}"
                         + ("" if case.K is None else f", K = {case.K:g}") + f", seed {case.seed}", plan.snaps[key]))
    written = snapshot_figure(rows, figures_dir / "fig_snapshots.png")
    if "dry" in plan.snaps:
        written += velocity_profile_figure(plan.cases["dry"].path, figures_dir / "fig_velocity_profile.png",
                                           snap=plan.snaps["dry"])
    return written


# ----------------------------------------------------------------------------- report
def section(plan, figures_written=()):
    """Markdown of the report's "Snapshots" section."""
    out = ["## 7c. Snapshots: what the silo looks like\n",
           f"Cases from `{plan.folder}`; each row of `fig_snapshots.png` is a vertical slice "
           "|y| < d63/2 through the silo's axis at the saved frames (the opening, 25/50/75 % of the "
           "mass discharged, the end), spheres at their true radius coloured by speed, walls drawn. "
           f"Positions: `<case>/{FILE}` written by silo.py, so the figures redraw without DEM.\n"]
    rows = []
    for key, rule in REGIMES:
        case = plan.cases.get(key)
        snap = plan.snaps.get(key)
        frames = ", ".join(f"{n} ({t:.2f} s)" for n, t, *_ in snap["frames"]) if snap else "none"
        rows.append([key, rule, case.label() if case else "**missing**", frames])
    out.append("| row | chosen as | case | frames |\n|---|---|---|---|\n"
               + "".join("| " + " | ".join(r) + " |\n" for r in rows))
    if plan.notes or plan.problems:
        out.append("Missing or skipped:\n")
        out += [f"- {n}" for n in plan.notes] + [f"- {c}: {why}" for c, why in plan.problems]
        out.append("")
    dry = plan.snaps.get("dry")
    if dry is not None:
        numbers = profile_numbers(dry)
        t = np.atleast_1d(dry["profile_t_s"])
        out.append(f"Velocity profile of the dry case `{plan.cases['dry'].name}` (`fig_velocity_profile.png`): "
                   "mean vertical velocity v_z (m/s, negative = down) of the spheres within d63/2 of each "
                   "height, in bins across the section, averaged over "
                   + (f"t = {t.min():.2f}-{t.max():.2f} s ({len(t)} record frames from the 25 % frame)" if len(t)
                      else "no frame (25 % never reached)")
                   + f". Centre: the two middle bins; wall: the two outer bins; mass flow when the walls' "
                   f"downward speed is at least {MASS_FLOW_INDEX:g} of the centre's.\n")
        edges = np.asarray(dry["profile_x_edges_m"], float)
        centres = 0.5 * (edges[:-1] + edges[1:])
        header = ["z (m)"] + [f"x = {1e3 * x:+.0f} mm" for x in centres] + ["mean", "centre/wall", "verdict"]
        lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        for p in numbers:
            cells = [f"{p['z_m']:.2f}"] + [f"{num(v, FIXED[3])} ({c})" for v, c in zip(p["vz_m_s"], p["count"])]
            cells += [num(p["mean_m_s"], FIXED[3]), num(p["ratio"], "{:.2f}"), p["verdict"]]
            lines.append("| " + " | ".join(cells) + " |")
        out.append("\n".join(lines) + "\n\n(v_z in m/s, in brackets the sphere samples of the bin.)\n")
    if figures_written:
        out.append("Figures: " + ", ".join(f"`{p}`" for p in figures_written) + "\n")
    return "\n".join(out)
