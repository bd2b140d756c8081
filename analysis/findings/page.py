"""results/FINDINGS.md: the study's question and answer on one page, generated from the summaries
(`python -m analysis.findings [--results results] [--out results/FINDINGS.md]`, __main__.py).

Every number on the page is a `Fact`: a value read from a generated summary (a JSON file under
results/, at an RFC 6901 pointer, or a combination of several: sum, min, max, product, count)
or a named constant of the analysis or of the paper (analysis/core/paper.py). The page's last table
says where each claim's evidence is; tests/test_findings.py reads every fact back from its source.
"""
import json
import os
import re
from dataclasses import dataclass, field
from pathlib import Path

from ..alpha import observables
from ..core import paper

REPO = Path(__file__).resolve().parents[2]
SUMMARY = "transition_summary.json"
BRIDGE_SUMMARY = "bridge_model_summary.json"
JENIKE_SUMMARY = "jenike_summary.json"
#: the figures that carry the answer, shown inline (two per row)
FIGURES = (("fig_regime_map", "outcome per (c*, K) over seeds"),
           ("fig_parch", "P(arch) per c* and K with exact 95 % intervals"),
           ("fig_alpha_beta_observables", "alpha and beta* per observable and window"),
           ("fig7_height_loss", "Fig. 7 redone on the paper's observable"),
           ("fig6_dry_discharge", "the dry discharge against the experiment"))


#: the modules whose named constants the page cites ("py:<name>.<CONSTANT>")
CONSTANT_MODULES = {"paper": paper, "observables": observables}


@dataclass
class Fact:
    """A number (or name) on the page and where it comes from.

    source: a results/ JSON file (repository path) or "py:<module>.NAME" (a constant of one of
    CONSTANT_MODULES, or of this module: "py:findings.NAME");
    pointers: RFC 6901 pointers into the JSON ("" for a constant); op: how the values at the
    pointers combine ("value", "sum", "min", "max", "product", "count": the number of pointers);
    scale: the value on the page = scale x the combined value (e.g. 1e3 for m -> mm)."""
    value: object
    fmt: str
    source: str
    pointers: list = field(default_factory=list)
    op: str = "value"
    scale: float = 1.0

    @property
    def text(self):
        if isinstance(self.value, bool):
            return "yes" if self.value else "no"
        if isinstance(self.value, str):
            return self.value
        return self.fmt.format(self.value if self.scale == 1.0 else self.value * self.scale)


def escape(key):
    """A JSON object key as an RFC 6901 reference token."""
    return str(key).replace("~", "~0").replace("/", "~1")


def resolve(doc, pointer):
    """The value at an RFC 6901 pointer of a parsed JSON document."""
    node = doc
    for token in pointer.split("/")[1:] if pointer else []:
        token = token.replace("~1", "/").replace("~0", "~")
        node = node[int(token)] if isinstance(node, list) else node[token]
    return node


def combine(values, op):
    """The values at a fact's pointers combined by `op`."""
    if op == "value":
        return values[0]
    if op == "sum":
        return sum(values)
    if op == "min":
        return min(values)
    if op == "max":
        return max(values)
    if op == "product":
        out = 1.0
        for v in values:
            out *= v
        return out
    if op == "count":
        return len(values)
    raise ValueError(f"op={op!r}")


def constant(source):
    """The value of a constant source 'py:<module>.<NAME>', <module> one of CONSTANT_MODULES."""
    module, name = source[3:].rsplit(".", 1)
    return globals()[name] if module == "findings" else getattr(CONSTANT_MODULES[module], name)


def source_value(fact, repo=REPO):
    """A fact's value read anew from its source (what the test compares with)."""
    if fact.source.startswith("py:"):
        return constant(fact.source)
    doc = json.loads((repo / fact.source).read_text())
    return combine([resolve(doc, p) for p in fact.pointers], fact.op)


class Page:
    """The facts of one page, each named once; `f(key, ...)` adds one and returns its text."""

    def __init__(self, summary, summary_path):
        self.s, self.path, self.facts = summary, summary_path, {}

    def f(self, key, pointers, fmt="{:.2f}", op="value", scale=1.0, source=None):
        pointers = [pointers] if isinstance(pointers, str) else list(pointers)
        if source is None:
            value = combine([resolve(self.s, p) for p in pointers], op)
            source = self.path
        elif source.startswith("py:"):
            value, pointers = constant(source), []
        else:
            value = combine([resolve(json.loads((REPO / source).read_text()), p) for p in pointers], op)
        self.facts[key] = Fact(value, fmt, source, pointers, op, scale)
        return self.facts[key].text

    def text(self, key):
        """The page text of a fact already added."""
        return self.facts[key].text

    def const(self, key, name, fmt="{:g}", scale=1.0):
        return self.f(key, [], fmt, scale=scale, source=f"py:{name}")


def _cell_ptr(i, *rest):
    return "/cells/" + str(i) + "".join("/" + escape(r) for r in rest)


def _rate(page, key, ptr):
    """'k/n [lo, hi]' of a rate_dict at `ptr`, every number a fact."""
    return (f"{page.f(key + '.k', ptr + '/k', '{:d}')}/{page.f(key + '.n', ptr + '/n', '{:d}')} "
            f"[{page.f(key + '.lo', ptr + '/lo')}, {page.f(key + '.hi', ptr + '/hi')}]")


def _dry_T_d(p, s, ans, claims):
    """1. The dry T_d against the experiment. Appends its answers and claims."""
    base = s["dry_sensitivity"]["base"]
    inside = [(i, r) for i, r in enumerate(s["dry_sensitivity"]["rows"]) if r["in_band"]]
    sent = (f"The dry silo empties in T_d = {p.f('dry.T_d', '/dry_sensitivity/base/T_d_mean_s', '{:.3f}')} s (mean of "
            f"{p.f('dry.n', [f'/dry_sensitivity/base/seeds/{k}' for k in range(len(base['seeds']))], '{:d}', 'count')} "
            f"seeds), {'inside' if base['in_band'] else 'outside'} the experiment's "
            f"{p.const('exp.T_d', 'paper.T_D_EXP_S')} ± {p.const('exp.err', 'paper.T_D_EXP_ERR_S')} s")
    if inside:
        bits = []
        for i, r in inside:
            (param, vals), = list(r["values"].items())[:1]
            bits.append(f"{param} = {p.f(f'dry.var{i}.value', f'/dry_sensitivity/rows/{i}/values/{escape(param)}/0', '{:g}')}"
                        f" ({p.f(f'dry.var{i}.T_d', f'/dry_sensitivity/rows/{i}/T_d_mean_s', '{:.3f}')} s)")
        sent += "; of the contact-parameter variants, " + " and ".join(bits) + " bring it into that band"
    ans.append(sent + ".")
    claims.append(("dry T_d against the experiment", "`dry_sensitivity`", "fig6_dry_discharge"))


def _arching(p, s, ans, claims):
    """2. K = 1 over c*; 3. where the silo arches and how sharply. Appends its answers and claims."""
    cells = s["cells"]
    k1 = [i for i, c in enumerate(cells) if c["K"] == 1.0]
    if k1:
        cs = [cells[i]["cstar"] for i in k1]
        lo_i, hi_i = k1[cs.index(min(cs))], k1[cs.index(max(cs))]
        ans.append(
            f"At the calibrated bridge force (K = {p.f('k1.K', _cell_ptr(k1[0], 'K'), '{:g}')}) "
            f"{p.f('k1.arched', [_cell_ptr(i, 'P_arch', 'k') for i in k1], '{:d}', 'sum')} of "
            f"{p.f('k1.n', [_cell_ptr(i, 'n') for i in k1], '{:d}', 'sum')} records over c* = "
            f"{p.f('k1.cmin', _cell_ptr(lo_i, 'cstar'), '{:g}')}-{p.f('k1.cmax', _cell_ptr(hi_i, 'cstar'), '{:g}')} "
            f"arched, and their T_d stays within {p.f('k1.ratio_min', [_cell_ptr(i, 'T_d_over_dry', 'min') for i in k1], '{:.2f}', 'min')}-"
            f"{p.f('k1.ratio_max', [_cell_ptr(i, 'T_d_over_dry', 'max') for i in k1], '{:.2f}', 'max')} x the dry T_d of the "
            "same seed: liquid bridges of the calibrated strength do not stop this silo.")
        claims.append(("K = 1 over c*", "`cells` (K = 1)", "fig_parch"))
    wet = [(i, c) for i, c in enumerate(cells) if c["K"] is not None]
    ck = {i: c["K"] * c["cstar"] for i, c in wet}
    never = [i for i, c in wet if c["P_arch"]["k"] == 0]
    always = [i for i, c in wet if c["P_arch"]["k"] == c["n"]]
    if never and always:
        top_never = max(never, key=lambda i: ck[i])
        low_always = min(always, key=lambda i: ck[i])
        between = sorted((i for i, _ in wet if ck[top_never] < ck[i] < ck[low_always]), key=lambda i: ck[i])
        below = [i for i in never if ck[i] <= ck[top_never]]
        above = [i for i, _ in wet if ck[i] >= ck[low_always]]
        clean = all(ck[i] < ck[low_always] for i in never) and all(cells[i]["P_arch"]["k"] == cells[i]["n"]
                                                                   for i in above)
        sent = (f"The silo arches only above a bridge strength c*K of about "
                f"{p.f('arch.ck_never', [_cell_ptr(top_never, 'K'), _cell_ptr(top_never, 'cstar')], '{:g}', 'product')}"
                f"-{p.f('arch.ck_always', [_cell_ptr(low_always, 'K'), _cell_ptr(low_always, 'cstar')], '{:g}', 'product')}"
                f": no record at c*K <= {p.text('arch.ck_never')} arched "
                f"({p.f('arch.n_never', [_cell_ptr(i, 'n') for i in below], '{:d}', 'sum')} records)"
                + (f", every record at c*K >= {p.text('arch.ck_always')} did "
                   f"({p.f('arch.n_always', [_cell_ptr(i, 'n') for i in above], '{:d}', 'sum')})" if clean else "")
                + (", and in between " + "; ".join(
                    f"K = {p.f(f'arch.b{i}.K', _cell_ptr(i, 'K'), '{:g}')}, c* = "
                    f"{p.f(f'arch.b{i}.c', _cell_ptr(i, 'cstar'), '{:g}')} arched in "
                    f"{_rate(p, f'arch.b{i}', _cell_ptr(i, 'P_arch'))}" for i in between) if between else "")
                + ": a sharp transition, not a gradual one.")
        ans.append(sent)
        claims.append(("where the silo arches and how sharply", "`cells` (P_arch)", "fig_regime_map"))


def _irregular(p, s, ans, claims, repo):
    """4. The irregular regime. Appends its answers and claims."""
    model = _wet_model(s, repo)
    rows = s["records"]
    emp = [i for i, r in enumerate(rows) if r["cstar"] > 0 and r.get("T_d_over_dry") is not None]
    if s["irregular"]["exists"] is not None:
        slow = max(emp, key=lambda i: rows[i]["T_d_over_dry"]) if emp else None
        ans.append(
            ("An irregular regime (emptying at least " if not s["irregular"]["exists"] else "The irregular regime (") +
            f"{p.f('irr.factor', '/thresholds/slow_factor', '{:g}')}x slower than dry, or intermittent) "
            + ("was not found" if not s["irregular"]["exists"] else "was found") + " with the records' wet "
            "contact law (" + p.f("irr.model", model[1], source=model[0]) + ")"
            + (f": the slowest emptied wet record took {p.f('irr.slowest', [f'/records/{i}/T_d_over_dry' for i in emp], '{:.2f}', 'max')}"
               " x the dry T_d" if slow is not None else "") + "; the silo goes from mass flow to arching directly.")
        claims.append(("irregular regime", "`irregular`", "fig_regime_map"))


def _alpha_and_beta(p, s, ans, claims):
    """5-7. What alpha and beta* tell, and which observable the paper meant. Appends its answers and claims."""
    ob = s.get("observables") or {}
    pm = ob.get("paper_match")
    if pm:
        ans.append(
            f"The paper's Fig. 7a curve is nearly linear (h*(0.5) = {p.f('pm.paper', '/observables/paper_match/paper_h_half', '{:.3f}')} h_bed) "
            f"and matches the mass-equivalent height loss h_bed (1 - m/m0) (rmse "
            f"{p.f('pm.mass', '/observables/paper_match/observables/mass/rmse_m/median', '{:.1f}', scale=1e3)} mm) better than "
            f"the free-surface loss (h*(0.5) = {p.f('pm.surf_half', '/observables/paper_match/observables/surface/h_half/median', '{:.3f}')}, "
            f"rmse {p.f('pm.surf', '/observables/paper_match/observables/surface/rmse_m/median', '{:.1f}', scale=1e3)} mm), whose "
            "convex shape comes from the hopper; Fig. 7/8 here fit the mass-equivalent loss.")
        claims.append(("which observable the paper meant", "`observables.paper_match`", "fig7_height_loss"))
    recs = ob.get("records") or {}
    if recs:
        emptied = [c for c, r in recs.items() if r.get("T_d_s") is not None]
        bound = [c for c in emptied if (recs[c]["surface"]["whole"].get("at_bound"))]
        bound_m = [c for c in emptied if (recs[c]["mass"]["whole"].get("at_bound"))]
        late = [c for c in emptied if recs[c]["surface"]["late"].get("alpha") is not None]
        corr = {(c["observable"], c["window"], c["param"], c["target"]): i for i, c in enumerate(ob["correlations"])}
        described = [c for c in emptied if any(recs[c][o][w].get("alpha") is not None
                                               for o in ("surface", "mass") for w in ("whole", "late"))]
        if not late:                # eq. (8) does not describe the records: no alpha, no beta* is read
            ans.append(
                f"Eq. (8) describes the free-surface record after the first "
                f"{p.const('late', 'observables.LATE_FRACTION', '{:.0f}', 100)} % of the mass on none of the "
                f"{p.f('a.emptied', [f'/observables/records/{escape(c)}/T_d_s' for c in emptied], '{:d}', 'count')} "
                f"emptied transition records, and some observable or window on "
                f"{p.f('a.described', [f'/observables/records/{escape(c)}/T_d_s' for c in described], '{:d}', 'count')} "
                "of them: a fit that "
                "leaves residuals many times the noise of its record, and structured (a runs test), offers no "
                "alpha and no beta* as a reading, and none is read here.")
            claims.append(("what alpha and beta* tell", "`observables.records`", "fig_alpha_beta_observables"))
        else:
            i_a = corr[("surface", "late", "alpha", "cK")]
            ans.append(
                f"alpha is set by the observable and the window, not by cohesion: fitted to the whole record it sits at "
                f"its bound 1 on {p.f('a.bound', [f'/observables/records/{escape(c)}/surface/whole/at_bound' for c in bound], '{:d}', 'count')} "
                f"of {p.f('a.emptied', [f'/observables/records/{escape(c)}/T_d_s' for c in emptied], '{:d}', 'count')} emptied records "
                f"for the free surface and on {p.f('a.bound_m', [f'/observables/records/{escape(c)}/mass/whole/at_bound' for c in bound_m], '{:d}', 'count')} "
                f"for the mass-equivalent loss; without the first {p.const('late', 'observables.LATE_FRACTION', '{:.0f}', 100)} % of "
                f"the mass the free-surface alpha is {p.f('a.late_min', [f'/observables/records/{escape(c)}/surface/late/alpha' for c in late], '{:.2f}', 'min')}-"
                f"{p.f('a.late_max', [f'/observables/records/{escape(c)}/surface/late/alpha' for c in late], '{:.2f}', 'max')} "
                f"with no monotone trend in c*K (Spearman rho = {p.f('a.rho', f'/observables/correlations/{i_a}/rho', '{:+.2f}')}, "
                f"p = {p.f('a.p', f'/observables/correlations/{i_a}/p', '{:.2g}')}).")
            i_b = corr[("surface", "whole", "beta", "T_d")]
            i_bk = corr[("surface", "whole", "beta", "cK")]
            low = [c for c in emptied if recs[c]["K"] is None or recs[c]["K"] <= BETA_LOW_K]
            high = [c for c in emptied if recs[c]["cK"] >= BETA_HIGH_CK]
            sent = (f"beta* carries the signal: on the free surface it is "
                    f"{p.f('b.low_min', [f'/observables/records/{escape(c)}/surface/whole/beta' for c in low], '{:.1f}', 'min')}-"
                    f"{p.f('b.low_max', [f'/observables/records/{escape(c)}/surface/whole/beta' for c in low], '{:.1f}', 'max')} on "
                    f"every dry and K <= {p.const('b.lowK', 'findings.BETA_LOW_K')} record")
            if high:
                sent += (f" and {p.f('b.high_min', [f'/observables/records/{escape(c)}/surface/whole/beta' for c in high], '{:.1f}', 'min')}-"
                         f"{p.f('b.high_max', [f'/observables/records/{escape(c)}/surface/whole/beta' for c in high], '{:.1f}', 'max')} "
                         f"for c*K >= {p.const('b.ck', 'findings.BETA_HIGH_CK')}")
            sent += (f", with rank correlation {p.f('b.rho_T', f'/observables/correlations/{i_b}/rho', '{:+.2f}')} "
                     f"(p = {p.f('b.p_T', f'/observables/correlations/{i_b}/p', '{:.2g}')}) with T_d and "
                     f"{p.f('b.rho_K', f'/observables/correlations/{i_bk}/rho', '{:+.2f}')} "
                     f"(p = {p.f('b.p_K', f'/observables/correlations/{i_bk}/p', '{:.2g}')}) with c*K: it measures how slowly "
                     "the silo empties.")
            ans.append(sent)
            claims.append(("what alpha and beta* tell", "`observables.correlations`, `observables.records`",
                           "fig_alpha_beta_observables"))

    if not recs:
        ans.append("What alpha and beta* of eq. (8) tell per observable and window is not in this summary yet "
                   "(it predates that analysis: `make figures` adds it).")


def _forecast(p, s, ans, claims):
    """8. The arch forecast on held-out seeds. Appends its answers and claims."""
    fc = [(i, f) for i, f in enumerate(s.get("forecast") or []) if f["basis"] == "mass"
          and f["hit_rate"]["p"] is not None and f["false_alarm_rate"]["p"] is not None]
    if fc:
        i, best = max(fc, key=lambda x: (x[1]["hit_rate"]["p"] - x[1]["false_alarm_rate"]["p"], -x[1]["fraction"]))
        alpha_row = next((j for j, f in fc if f["feature"] == "alpha" and f["fraction"] == best["fraction"]), None)
        sent = (f"Forecast from the first {p.f('fc.frac', f'/forecast/{i}/fraction', '{:.0f}', scale=100)} % of the "
                f"mass on held-out seeds, the best feature ({best['feature']}) warns of {_rate(p, 'fc.hit', f'/forecast/{i}/hit_rate')} "
                f"of the arches with false alarms on {_rate(p, 'fc.fa', f'/forecast/{i}/false_alarm_rate')} of the others")
        if alpha_row is not None and alpha_row != i:
            sent += (f"; alpha there: {_rate(p, 'fc.a.hit', f'/forecast/{alpha_row}/hit_rate')} and "
                     f"{_rate(p, 'fc.a.fa', f'/forecast/{alpha_row}/false_alarm_rate')}")
        n_late = p.f("fc.late", f"/forecast/{i}/n_arched_before_point", "{:d}")
        ans.append(sent + f" ({n_late} records arched before that point and got no warning).")
        claims.append(("arch forecast", "`forecast`", None))


def _campaigns(p, results, ans, claims):
    """9. The bridge-model campaign; 10. Jenike against the DEM (each when its summary exists). Appends its answers and claims."""
    bridge = results / BRIDGE_SUMMARY
    if bridge.is_file():
        b = json.loads(bridge.read_text())
        brel = str(results / BRIDGE_SUMMARY)
        ans.append("Bridge-model campaign (`results/bridge-model`): " + p.f("bridge.sentence", "/sentence", source=brel)
                   if "sentence" in b else "The bridge-model campaign's summary has no sentence yet.")
        if b.get("alpha_sentence"):
            ans.append("Alpha on its designs (paper's observable; criteria fixed before the fits): "
                       + p.f("bridge.alpha", "/alpha_sentence", source=brel))
        claims.append(("bridge-model campaign", None, "fig_bridge_model_map", BRIDGE_SUMMARY))
    else:
        ans.append("The bridge-model campaign (wall bridges, constant-volume bridges, vibration; "
                   "`results/bridge-model/README.md`) is under way; its result is not in this answer yet.")

    # 10. Jenike against the DEM
    jenike = results / JENIKE_SUMMARY
    if jenike.is_file() and "sentence" in json.loads(jenike.read_text()):
        ans.append("Jenike against the DEM (`results/jenike.md`): "
                   + p.f("jenike.sentence", "/sentence", source=str(jenike)))
        claims.append(("Jenike against the DEM", None, "fig_jenike", JENIKE_SUMMARY))


def build(results="results", repo=REPO):
    """(markdown, facts) of the page from <results>/transition_summary.json (and the bridge-model
    summary when it exists). Raises FileNotFoundError when the transition summary is missing."""
    results = Path(results)
    rel = os.path.relpath(results / SUMMARY, repo) if (results / SUMMARY).is_absolute() else str(results / SUMMARY)
    s = json.loads((results / SUMMARY).read_text())
    p = Page(s, rel)
    ans, claims = [], []
    _dry_T_d(p, s, ans, claims)
    _arching(p, s, ans, claims)
    _irregular(p, s, ans, claims, repo)
    _alpha_and_beta(p, s, ans, claims)
    _forecast(p, s, ans, claims)
    _campaigns(p, results, ans, claims)

    md = ["# Findings: what the DEM silo and eq. (8) say\n",
          "Generated by `analysis/findings.py` from `results/transition_summary.json` (`make figures`); every "
          "number below is read from it or from `analysis/paper.py` (tests/test_findings.py checks each). "
          "Details: [report.md](report.md).\n",
          "**Question.** As capillary cohesion rises, does the paper's silo go from mass flow through an "
          "irregular regime to blockage, and does the order alpha of the fractional oscillator eq. (8) "
          "announce it?\n",
          "**Answer.**\n", *[f"{k + 1}. {a}" for k, a in enumerate(ans)], "",
          _figures_html(), "",
          "| claim | evidence | figure |", "|---|---|---|"]
    md += [_evidence_row(*c) for c in claims]
    return "\n".join(md) + "\n", p.facts


def _evidence_row(claim, keys, fig, source=SUMMARY):
    """One row of the evidence table: the claim, the summary file it is read from (and the keys in
    it, if any), and its figure."""
    evidence = f"`results/{source}`" + (f": {keys}" if keys else "")
    return f"| {claim} | {evidence} | " + (f"`figures/{fig}.png`" if fig else "-") + " |"


#: c*K from which the beta* range of the strongest bridges is given; K up to which the weak ones
BETA_HIGH_CK = 5
BETA_LOW_K = 1


def _wet_model(summary, repo=REPO):
    """(meta.json path, pointer) of the wet contact law of the first wet study record."""
    for r in summary["records"]:
        if r["cstar"] > 0:
            folder = summary["folders"]["transition"] or "results/transition"
            path = Path(folder) / r["case"].split("/", 1)[1] / "meta.json"
            rel = os.path.relpath(path, repo) if path.is_absolute() else str(path)
            meta = json.loads((repo / rel).read_text())
            if ((meta.get("inputs") or {}).get("capillary") or {}).get("model"):
                return rel, "/inputs/capillary/model"
    return "py:findings.NO_WET_MODEL", ""


NO_WET_MODEL = "no wet"


def _figures_html():
    cells = [f'<td><img src="../figures/{name}.png" width="100%"><br><sub>{text}</sub></td>' for name, text in FIGURES]
    rows = ["<tr>" + "".join(cells[i:i + 2]) + "</tr>" for i in range(0, len(cells), 2)]
    return "<table>" + "".join(rows) + "</table>"




#: names on the page that contain digits but are not quantities: figure / equation / section
#: labels, the point t* = 0.5 of h*(0.5), the formula h_bed (1 - m/m0), list numbers
LABELS = (r"Fig\. \d+[a-d]?(?:/\d+)?", r"eq\. \(\d+\)", r"Sect\. \d+", r"h\*\(0\.5\)", r"\(1 - m/m0\)",
          r"(?m)^\d+\. ")
NUMBER = r"(?<![\w.*])[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?"


def unsourced_numbers(text, facts):
    """The numbers in the prose of `text` (code spans, HTML and the evidence table left out) that
    are not the page text of some fact: each is a number typed by hand."""
    prose = text.split("\n| claim |", 1)[0]
    prose = re.sub(r"`[^`]*`", " ", prose)
    prose = re.sub(r"(?s)<table>.*?</table>", " ", prose)
    prose = re.sub(r"\]\([^)]*\)", "]", prose)
    numeric = [f for f in facts.values() if isinstance(f.value, (int, float)) and not isinstance(f.value, bool)]
    for fact in sorted((f for f in facts.values() if f not in numeric), key=lambda f: -len(f.text)):
        prose = prose.replace(str(fact.text), " ")       # a sentence fact whole, labels and all
    for label in LABELS:
        prose = re.sub(label, " ", prose)
    for fact in sorted(numeric, key=lambda f: -len(f.text)):
        prose = re.sub(r"(?<![\w.])" + re.escape(fact.text) + r"(?!\.?\d)", " ", prose)
    return re.findall(NUMBER, prose)
