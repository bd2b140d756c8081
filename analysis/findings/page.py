"""results/FINDINGS.md, results/claims.csv and the README's summary line, all from the claims table
(claims.py): `python -m analysis.findings [--results results] [--readme README.md]` (__main__.py).

FINDINGS is an abstract for a granular-flow reader: at most MAX_FINDINGS numbered findings of one sentence
each with its figure, the design codes and c*K spelled out once, and a closing line on what the study does
not show; at most MAX_WORDS words. Every statement carries its claim marker (claims.Claim.marker).
"""
import re
from pathlib import Path

from . import claims as claims_mod

REPO = Path(__file__).resolve().parents[2]
MAX_FINDINGS = 8
MAX_WORDS = 600
README_START, README_END = "<!-- summary:start -->", "<!-- summary:end -->"

TERMS = ("Terms: SD = Scholtès' constant-suction bridges with dry walls, SW = the same with wet walls (wall "
         "bridges), VD = constant-volume (Willett) bridges with dry walls, VW = constant-volume bridges with wet walls. "
         "c*K is the bridge strength: the paper's cohesion scale c* = c / c_max times K, the factor on the "
         "physical bridge force. t90 is the time for 90 % of the mass that leaves, T_d the last exit; \"x dry\" "
         "compares with the median of the design's dry seeds; intervals are exact 95 % binomial ones.")


def _figure_link(claim):
    return f" ([figure](../{claim.figure}))" if claim.figure else ""


def findings_text(claims):
    """The FINDINGS.md text of a claims list."""
    shown = [c for c in claims if c.finding][:MAX_FINDINGS]
    scope = next((c for c in claims if c.id == "scope"), None)
    md = ["# Findings: the DEM silo against the paper\n",
          "The paper (Sect. 4): as liquid bridges make the peas cohesive, the silo goes from mass flow through a "
          "slow, irregular discharge to blockage, and the order alpha of eq. (8) falls as blockage nears. "
          "A YADE model of the silo shows:\n",
          TERMS + "\n"]
    md += [f"{k + 1}. {c.sentence}{_figure_link(c)} {c.marker}" for k, c in enumerate(shown)]
    md.append("")
    if scope:
        md.append(f"{scope.sentence} {scope.marker}\n")
    md.append("Each claim's question, answer and evidence: [claims.csv](claims.csv); reports: [report.md](report.md).")
    return "\n".join(md) + "\n"


def readme_summary(claims):
    """The README's one-line summary: the answers of the headline questions, each with its marker."""
    by = {c.id: c for c in claims}
    parts = []
    for cid, yes, no in (("arching", "the silo arches once the bridges are strong enough",
                          "the silo does not arch"),
                         ("irregular", "wet walls give slowed discharges", "no slowed or stalling discharge"),
                         ("paper_regime", "the paper's S-shaped slow regime is reproduced",
                          "the paper's S-shaped slow regime is not reproduced"),
                         ("alpha", "alpha falls towards blockage on fits that describe the records",
                          "alpha's fall towards blockage is not shown (eq. (8) does not describe the wet records)")):
        c = by.get(cid)
        if c is not None:
            parts.append(f"{yes if c.answer == 'yes' else no} {c.marker}")
    return "In short: " + "; ".join(parts) + ". See [results/FINDINGS.md](results/FINDINGS.md)."


def with_readme_summary(readme_text, claims):
    """The README text with its summary block replaced (the block's markers must be there)."""
    if README_START not in readme_text or README_END not in readme_text:
        raise ValueError(f"README has no {README_START} ... {README_END} block")
    pattern = re.compile(re.escape(README_START) + ".*?" + re.escape(README_END), re.S)
    return pattern.sub(lambda _: f"{README_START}\n{readme_summary(claims)}\n{README_END}", readme_text)


def word_count(text):
    """Words of a markdown page, markers and link targets left out."""
    text = claims_mod.MARKER.sub("", text)
    text = re.sub(r"\]\([^)]*\)", "]", text)
    return len(re.findall(r"[A-Za-z0-9][\w.*'/-]*", text))


def build(results="results"):
    """(FINDINGS text, claims csv text, claims) from the summaries under `results`."""
    claims = claims_mod.build(results)
    return findings_text(claims), claims_mod.to_csv(claims), claims
