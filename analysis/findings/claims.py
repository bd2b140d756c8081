"""The claims table: every question the study answers, its answer (yes / no / open), the one sentence that
states it, the evidence file and the figure. FINDINGS.md, the README's summary line and each study report's
headline are generated from it (page.py), and tests/test_claims.py fails when two outputs answer a question
differently.

Each claim is computed from the generated summaries (results/transition_summary.json,
results/bridge_model_summary.json, results/jenike_summary.json) and, for the paper's own protocol, from the
records of results/paper-protocol through the one classifier (analysis.core.classify). No number is typed in.
Every output that states a claim carries the marker `<!-- claim:ID=ANSWER -->` beside it (`marker`).
"""
import csv
import io
import json
import re
from dataclasses import asdict, dataclass
from pathlib import Path

from ..core import classify, paper
from ..paper_protocol import kb

ANSWERS = ("yes", "no", "open")
MARKER = re.compile(r"<!-- claim:([A-Za-z_.]+)=(yes|no|open) -->")
TRANSITION = "transition_summary.json"
BRIDGE = "bridge_model_summary.json"
JENIKE = "jenike_summary.json"
#: the paper's emptying times (Sect. 4) over its dry one: T / T_dry at c* = 0.1 and 0.25
PAPER_T_OVER_DRY = {c: paper.T_TOTAL_S[c] / paper.T_TOTAL_S[0.0] for c in (0.1, 0.25)}


@dataclass(frozen=True)
class Claim:
    """One row of the claims table. `finding`: the sentence FINDINGS prints (None: the table only)."""
    id: str
    question: str
    answer: str
    sentence: str
    evidence: str
    figure: str = None
    finding: bool = True

    def __post_init__(self):
        if self.answer not in ANSWERS:
            raise ValueError(f"claim {self.id}: answer {self.answer!r}, allowed {ANSWERS}")

    @property
    def marker(self):
        """The marker an output puts beside its statement of this claim."""
        return f"<!-- claim:{self.id}={self.answer} -->"


def _load(results, name):
    path = Path(results) / name
    if not path.is_file():
        raise FileNotFoundError(f"{path}: missing (run `make figures`)")
    return json.loads(path.read_text())


def load_bridge(results):
    """The bridge-model summary (its cells draw fig_answer)."""
    return _load(results, BRIDGE)


def _range(lo, hi, fmt="{:.2f}"):
    a, b = fmt.format(lo), fmt.format(hi)
    return a if a == b else f"{a}-{b}"


def _ci(lo, hi):
    return f"interval {lo:.2f}-{hi:.2f}"


# ----------------------------------------------------------------------------- the transition study (SD)
def dry_time(t):
    """The dry DEM silo's T_d against the experiment (Fig. 6)."""
    base = t["dry_sensitivity"]["base"]
    per_seed = [float(v.split()[0]) for v in base["T_d_per_seed"].values()]
    inside = [r for r in t["dry_sensitivity"]["rows"] if r["in_band"]]
    names = {"mu_st": ("a static friction coefficient of", ""), "phi_w_deg": ("a wall friction angle of", " deg"),
             "betan": ("a normal damping ratio of", "")}
    fixes = " or ".join(f"{names.get(k, (k, ''))[0]} {v[0]:g}{names.get(k, (k, ''))[1]} ({r['T_d_mean_s']:.2f} s)"
                        for r in inside for k, v in list(r["values"].items())[:1])
    sentence = (f"The dry silo empties in T_d = {base['T_d_mean_s']:.2f} s ({len(per_seed)} seeds, "
                f"{_range(min(per_seed), max(per_seed))} s), "
                f"{'inside' if base['in_band'] else 'outside'} the experiment's {paper.T_D_EXP_S:g} ± "
                f"{paper.T_D_EXP_ERR_S:g} s" + (f"; {fixes} brings it inside" if fixes else "") + ".")
    return Claim("dry_time", f"Does the dry DEM silo empty within the experiment's {paper.T_D_EXP_S:g} ± "
                 f"{paper.T_D_EXP_ERR_S:g} s?", "yes" if base["in_band"] else "no", sentence,
                 f"results/{TRANSITION}: dry_sensitivity", "figures/fig6_dry_discharge.png")


def arching(t):
    """Where the Scholtès silo (SD) arches as c*K rises."""
    wet = [c for c in t["cells"] if c["K"] is not None]
    ck = lambda c: c["K"] * c["cstar"]
    never = [c for c in wet if c["P_arch"]["k"] == 0]
    always = [c for c in wet if c["P_arch"]["k"] == c["n"]]
    top_never = max(ck(c) for c in never)
    low_always = min(ck(c) for c in always)
    between = sorted((c for c in wet if top_never < ck(c) < low_always), key=ck)
    n_never = sum(c["n"] for c in wet if ck(c) <= top_never)
    n_always = sum(c["n"] for c in wet if ck(c) >= low_always)
    arched_above = sum(c["P_arch"]["k"] for c in wet if ck(c) >= low_always)
    mid = "; ".join(f"{c['P_arch']['k']} of {c['n']} at {ck(c):g} ({_ci(c['P_arch']['lo'], c['P_arch']['hi'])})"
                    for c in between)
    sentence = (f"With SD bridges the silo never arched at c*K <= {top_never:g} "
                f"({n_never} records) and arched in {arched_above} of {n_always} records at c*K >= {low_always:g}"
                + (f"; in between, {mid}" if mid else "") + ".")
    return Claim("arching", "Does the silo arch when the bridges are made stronger?", "yes", sentence,
                 f"results/{TRANSITION}: cells", "figures/fig_regime_map.png")


def observable(t):
    """Which height loss the paper's Fig. 7a plots."""
    pm = t["observables"]["paper_match"]
    obs = pm["observables"]
    sentence = (f"The paper's Fig. 7a matches the mass-equivalent height loss h_bed (1 - m/m0) of the dry records "
                f"(rmse {1e3 * obs['mass']['rmse_m']['median']:.1f} mm) better than the free-surface loss "
                f"(rmse {1e3 * obs['surface']['rmse_m']['median']:.1f} mm), so eq. (8) is fitted to the former.")
    return Claim("observable", "Does the paper's Fig. 7a plot the mass-equivalent height loss?",
                 "yes" if pm["best"] == "mass" else "no", sentence,
                 f"results/{TRANSITION}: observables.paper_match", "figures/fig7_height_loss.png", finding=False)


# ----------------------------------------------------------------------------- the bridge-model study
def _rows(b):
    """The bridge-model study's records (rows of the classifier's labels), dry controls left out."""
    return [r for r in b["records"] if not r["design"].startswith("dry")]


def calibrated(t, b):
    """The physical bridge (K = 1) on every design."""
    k1 = [c for c in t["cells"] if c["K"] == 1.0]
    n, arched = sum(c["n"] for c in k1), sum(c["P_arch"]["k"] for c in k1)
    lo = min(c["T_d_over_dry"]["min"] for c in k1 if c["T_d_over_dry"]["n"])
    hi = max(c["T_d_over_dry"]["max"] for c in k1 if c["T_d_over_dry"]["n"])
    phys = [d for row in b["physical_row"].values() for d in row.values() if isinstance(d, dict)]
    worst = max(d["T_d_over_dry"]["max"] for d in phys if d["T_d_over_dry"]["n"])
    sentence = (f"At the physical bridge force (K = 1, c* = {min(c['cstar'] for c in k1):g}-"
                f"{max(c['cstar'] for c in k1):g}) no record of any design took more than {worst:.2f} x its dry T_d "
                f"(the paper: {PAPER_T_OVER_DRY[0.1]:.1f}-{PAPER_T_OVER_DRY[0.25]:.1f} x), and {arched} of {n} SD "
                f"records arched (T_d {_range(lo, hi)} x dry).")
    return Claim("calibrated", "Do liquid bridges of the physical strength (K = 1) slow or stop the silo?",
                 "no", sentence, f"results/{TRANSITION}: cells (K = 1); results/{BRIDGE}: physical_row",
                 "figures/fig_parch.png")


def _label_counts(b):
    return b["labels"]


def irregular(b):
    """Is an irregular discharge found, and what it is (the classifier's labels per cell, without vibration)."""
    question = ("Does any cell without vibration show an irregular discharge (a slowed body, intermittent or "
                "S-shaped flow) in at least 3 of its at least 5 seeds?")
    cells = [c for c in b["cells"].values() if c.get("irregular_regime")]
    calm = [c for c in cells if not c["vib_gamma"]]
    if not calm:
        return Claim("irregular", question, "no", "No cell without vibration shows an irregular discharge in at least "
                     "3 of 5 seeds.", f"results/{BRIDGE}: cells", "figures/fig_answer.png")
    parts = []
    for c in calm:
        t90, res = c["t90_over_dry"], c.get("residue_pct") or {}
        shapes = " or ".join(c["irregular_shapes"])
        parts.append(f"{c['design']} at c*K {c['cstarK']:g}, where {c['n_irregular']} of {c['n']} seeds are a {shapes} "
                     f"(t90 {_range(t90['min'], t90['max'], '{:.1f}')} x dry)"
                     + (f" and leave {_range(res['min'], res['max'], '{:.0f}')} % of the mass on the walls"
                        if c["outcomes"].get("wall film") == c["n"] and res.get("n") else ""))
    vib = len(cells) - len(calm)
    sentence = (f"{len(calm)} cell{'s' if len(calm) != 1 else ''} without vibration show{'s' if len(calm) == 1 else ''} "
                "an irregular discharge in at least 3 of 5 seeds: " + "; ".join(parts)
                + (f" (and {vib} vibrated twin cell{'s' if vib > 1 else ''})" if vib else "") + ".")
    return Claim("irregular", question, "yes", sentence, f"results/{BRIDGE}: cells", "figures/fig_answer.png")


def paper_regime(b, protocol):
    """The paper's irregular regime (S-shaped, t90 >= 10 x dry, residue <= 2 %)."""
    rows = _rows(b)
    n_s = sum(1 for r in rows if r.get("s_shaped"))
    n_paper = sum(1 for r in rows if r.get("paper_like"))
    slowest = max((r["t90_over_dry"] for r in rows if r.get("t90_over_dry") is not None), default=None)
    sentence = (f"{n_paper} of {len(rows)} wet records {'has' if n_paper == 1 else 'have'} the paper's slow regime (S-shaped: fast, then slow, "
                f"then fast again, with t90 at least {classify.PAPER_T90:g} x dry and at most "
                f"{100 * classify.PAPER_RESIDUE:g} % left): {n_s} {'is' if n_s == 1 else 'are'} S-shaped"
                + (f", the slowest body takes {slowest:.1f} x the dry t90" if slowest else "")
                + (f", and {protocol}" if protocol else "") + ".")
    answer = "yes" if any(a["answer"] == "yes" for a in b["answers"] if a["id"].endswith(".paper_like")
                          and not a["id"].startswith("factor.")) else "no"
    return Claim("paper_regime", "Does any design reproduce the paper's slow, S-shaped irregular regime (paper-like "
                 "in at least 3 of 5 seeds of a cell)?", answer, sentence, f"results/{BRIDGE}: records; results/paper-protocol",
                 "figures/fig_answer.png")


def alpha(b):
    """Does alpha announce blockage (a fall towards blockage, on fits that describe the records)?"""
    a = b["alpha_claim"]
    per = b["alpha"]
    fits = "; ".join(f"{d} {per[d]['n_described']} of {per[d]['n_flowed']}"
                     + (" non-arched records" if k == 0 else "")
                     + f", up to c*K {max(per[d]['described_cstarK'], default=0.0):g}" for k, d in enumerate(sorted(per)))
    lo = min(per[d]["described_alpha"]["min"] for d in per if per[d]["described_alpha"]["n"])
    hi = max(per[d]["described_alpha"]["max"] for d in per if per[d]["described_alpha"]["n"])
    miss = max(per[d]["not_described_rmse_pct"]["max"] for d in per if per[d]["not_described_rmse_pct"]["n"])
    sentence = (f"Eq. (8) fits a wet record within {100 * a['rmse_max']:g} % of h_bed only where it flows like the dry "
                f"one ({fits}; alpha {_range(lo, hi)}) and misses the slower ones by up to {miss:.1f} %, so no fall "
                "of alpha towards blockage can be read.")
    return Claim("alpha", "Do the records show alpha falling towards blockage, with eq. (8) fits that describe "
                 f"them (rmse <= {100 * a['rmse_max']:g} % of h_bed)?", a["answer"], sentence,
                 f"results/{BRIDGE}: alpha", "figures/fig_alpha_beta_observables.png")


def vibration(b):
    """The perturbation: the pre-registered 5 seeds decide; the extension is exploratory."""
    v = b["perturbation"]
    rows = [r for r in b["vibration_comparison"] if r["design"] == "SD" and r["vib_gamma"] == 0.2]
    pre = next(r for r in rows if not r["exploratory"])
    ext = next((r for r in rows if r["exploratory"]), None)
    pct = lambda x: f"{100 * x:+.0f} %"
    sentence = (f"On the {pre['n_with']} seeds fixed in advance, a vertical vibration (Gamma {pre['vib_gamma']:g}) made "
                f"{pre['irregular_with']} of {pre['n_with']} SD seeds at c*K {pre['cstarK']:g} irregular against "
                f"{pre['irregular_without']} of {pre['n_without']} without (difference {pct(pre['difference'])}, "
                f"95 % interval {pct(pre['difference_lo'])} to {pct(pre['difference_hi'])}), so the question stays "
                + v["answer"]
                + (f"; seeds added after seeing those give {ext['irregular_with']} of {ext['n_with']} against "
                   f"{ext['irregular_without']} of {ext['n_without']} (exploratory)" if ext else "") + ".")
    return Claim("vibration", "Does a vertical vibration (Gamma 0.2) bring out the irregular regime, on the 5 "
                 "seeds fixed in advance?", v["answer"], sentence, f"results/{BRIDGE}: perturbation",
                 "figures/fig_bridge_model_map.png")


def study_answers(b):
    """The bridge-model study's own answers (per design, per factor, the stop rule), as claims of the table."""
    out = []
    for a in b["answers"]:
        because = a["because"][0].upper() + a["because"][1:]
        out.append(Claim(a["id"], a["question"], a["answer"], because.rstrip(".") + ".", a["evidence"],
                         a.get("figure"), finding=False))
    return out


def transition_irregular(t):
    """The transition study's (SD, c* x K) irregular-regime answer."""
    irr = t["irregular"]
    answer = "open" if irr["exists"] is None else "yes" if irr["exists"] else "no"
    return Claim("transition.irregular", "Does any (c*, K) cell of the transition study (SD) show an irregular "
                 "discharge in at least 3 of its at least 5 seeds?", answer, irr["sentence"].rstrip(".") + ".",
                 f"results/{TRANSITION}: irregular", "figures/fig_regime_map.png", finding=False)


def check_agreement(claims):
    """Raise ValueError where a headline claim and the per-design answers it summarises disagree."""
    by = {c.id: c.answer for c in claims}
    rules = {"irregular": [k for k in by if k.endswith(".irregular") and k[:2] in ("SD", "SW", "VD", "VW")],
             "paper_regime": [k for k in by if k.endswith(".paper_like") and not k.startswith("factor.")],
             "alpha": [k for k in by if k.endswith(".alpha")]}
    for cid, parts in rules.items():
        if cid in by and parts:
            expect = "yes" if any(by[k] == "yes" for k in parts) else "no"
            if by[cid] != expect:
                raise ValueError(f"claims: {cid} answers {by[cid]} but {', '.join(parts)} give {expect}")
    if "vibration" in by and "factor.vibration" in by and by["vibration"] != by["factor.vibration"]:
        raise ValueError(f"claims: vibration {by['vibration']} against factor.vibration {by['factor.vibration']}")


# ----------------------------------------------------------------------------- Jenike
def jenike(j):
    """Jenike's critical outlet against the DEM's, naming the verdicts that rest on a box failing its known answer."""
    boxes_checked = [j.get("known_answer") or {}] + list(j.get("known_answer_other_boxes") or [])
    failing = {k["box_m"] for k in boxes_checked if k.get("delta_ok") is False}
    good, weak = [], []
    for c in j.get("comparison") or []:
        if c.get("ratio") is None or c.get("b_crit_m") is None or c.get("b_DEM_m") is None:
            text = f"c*K {c['cstar_K']:g}: {c.get('verdict') or 'pending'}"
        else:
            text = (f"{c['ratio']:.1f} x at c*K {c['cstar_K']:g} ({100 * c['b_crit_m']:.1f} against "
                    f"{100 * c['b_DEM_m']:.1f} cm, {1e3 * c['box_m']:.0f} mm shear box: {c['verdict']})")
        (weak if c.get("box_m") in failing else good).append((c.get("verdict"), text))
    boxes = ", ".join(sorted(f"{1e3 * x:.0f} mm" for x in failing))
    sentence = ("Jenike's rule on the DEM's own flow functions asks, against the DEM silo's critical outlet, for "
                + ("; ".join(t for _, t in good) or "no verdict yet")
                + (f"; {len(weak)} other verdict(s) rest on the {boxes} shear box, which fails the cohesionless "
                   "known answer, and are not counted" if weak else "") + ".")
    verdicts = {v for v, _ in good}
    answer = ("yes" if verdicts == {"conservative"} else "no" if "unsafe" in verdicts and "conservative" not in
              verdicts else "open")
    return Claim("jenike", "Is Jenike's critical outlet, from the DEM's flow functions, conservative against the "
                 "DEM silo's critical outlet?", answer, sentence, f"results/{JENIKE}: comparison",
                 "figures/fig_jenike.png")


# ----------------------------------------------------------------------------- the paper's protocol
def protocol(results, b):
    """The paper's calibration (c* = 1 blocks): where the K_b search stands (analysis.paper_protocol.kb), from
    its records under the classifier. Returns (claim, the clause paper_regime adds)."""
    dry = classify.DryReference(**{k: tuple(v) if isinstance(v, list) else v
                                   for k, v in b["dry_classifier"]["dry-V"].items()})
    labels = kb.read_labels(Path(results) / "paper-protocol", dry)
    state = kb.kb_state(labels)
    if not state["coarse"]:
        return None, None
    left = {K: 100 * labels[1.0, K, 1].residue for K, _ in state["coarse"]}
    runs = ", ".join(f"K {K:g} {o} ({left[K]:.0f} % left)" for K, o in state["coarse"])
    conf = "; ".join(f"K {K:g}: {a} of {n} seeds arched" for K, (a, n) in sorted(state["confirm"].items()) if n)
    answer = "yes" if state["K_b"] is not None else "no" if state["done"] else "open"
    if state["K_b"] is not None:
        end = f"K_b = {state['K_b']:g}, the smallest K at which c* = 1 arches in {kb.ARCH_SEEDS} of {kb.SEEDS} seeds"
    elif state["done"]:
        end = f"no K up to {kb.K_GRID[-1]:g} arches in {kb.ARCH_SEEDS} of {kb.SEEDS} seeds"
    elif state["first_arched"] is not None:
        end = f"the first K that arches is {state['first_arched']:g}; its {kb.SEEDS} seeds (and the K below) are still running"
    else:
        end = "no K run yet arches at c* = 1"
    sentence = (f"Under the paper's own calibration (c* = 1 must arch; constant-volume bridges with wall bridges, VW), "
                f"the coarse pass so far gives {runs}" + (f"; {conf}" if conf else "") + f": {end}.")
    last = state["coarse"][-1][0]
    clause = (f"under the paper's calibration K_b = {state['K_b']:g}" if state["K_b"] is not None else
              f"under the paper's calibration c* = 1 first arches at K = {state['first_arched']:g}"
              if state["first_arched"] is not None else
              f"under the paper's calibration no K up to {last:g} has yet arched at c* = 1")
    return Claim("protocol", "Under the paper's protocol (c* = 1 is the force that blocks), is there a K at which "
                 "c* = 1 arches, to scale down from?", answer, sentence, "results/paper-protocol",
                 "figures/fig_answer.png", finding=False), clause


def scope(b, results):
    """What the study does not show: the range of models and strengths it ran."""
    rows = _rows(b)
    designs = sorted({r["design"] for r in rows})
    ck = [r["cstarK"] for r in rows]
    volumes = set()
    for folder in ("bridge-model", "paper-protocol"):
        for meta in Path(results, folder).glob("*/meta.json"):
            cap = (json.loads(meta.read_text()).get("inputs") or {}).get("capillary") or {}
            if cap.get("Vb_m3"):
                volumes.add(cap["Vb_m3"])
    vol = (f"one bridge volume ({next(iter(volumes)):.0e} m^3)".replace("e-0", "e-") if len(volumes) == 1 else
           f"{len(volumes)} bridge volumes")
    sentence = (f"This does not show that no DEM model of wet peas can give the paper's slow regime: only {len(designs)} designs at {vol} "
                f"and c*K {min(ck):g}-{max(ck):g} were run ({len(rows)} wet records); a larger bridge volume and the "
                "full paper protocol are still to run.")
    return Claim("scope", "Does the study show that no DEM model of these wet peas gives the paper's slow regime?",
                 "no", sentence, f"results/{BRIDGE}: records", None, finding=False)


def build(results="results"):
    """Every claim, in the order FINDINGS numbers them."""
    t, b, j = _load(results, TRANSITION), _load(results, BRIDGE), _load(results, JENIKE)
    proto, clause = protocol(results, b)
    out = [dry_time(t), calibrated(t, b), arching(t), irregular(b), paper_regime(b, clause), alpha(b),
           vibration(b), jenike(j), observable(t), scope(b, results), transition_irregular(t)]
    out += ([proto] if proto else []) + study_answers(b)
    check_agreement(out)
    return out


def to_csv(claims):
    """The claims table as CSV text (id, question, answer, sentence, evidence, figure)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["id", "question", "answer", "sentence", "evidence", "figure"])
    for c in claims:
        w.writerow([c.id, c.question, c.answer, c.sentence, c.evidence, c.figure or ""])
    return buf.getvalue()


def markers(text):
    """{claim id: [answers]} of the markers in a text."""
    out = {}
    for cid, ans in MARKER.findall(text):
        out.setdefault(cid, []).append(ans)
    return out


def disagreements(texts, claims):
    """[(claim id, {output: answers})] where an output's marker disagrees with the table or another output.
    texts: {output name: text}."""
    table = {c.id: c.answer for c in claims}
    bad = []
    for cid in sorted(set(table) | {k for t in texts.values() for k in markers(t)}):
        seen = {name: markers(t).get(cid) for name, t in texts.items() if markers(t).get(cid)}
        answers = {a for v in seen.values() for a in v}
        if cid not in table or answers - {table[cid]}:
            bad.append((cid, seen | {"claims table": [table.get(cid)]}))
    return bad


def as_dicts(claims):
    return [asdict(c) for c in claims]
