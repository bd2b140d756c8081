"""The repository's benches: speed and coverage tables that `make bench` prints.

fracosc_speed (the solver's and the fitter's speed and accuracy), fracosc_coverage (coverage of
the fit's intervals on synthetic records of known truth, its log and the trade table). Run from
the repository root: `python3 -m bench.fracosc_speed`, `python3 -m bench.fracosc_coverage`.
"""
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
#: the scene's plain-Python modules (params, case_io, sweep, ...): the one place the benches find them
YADE_SCRIPTS = REPO / "yade_scripts"
if str(YADE_SCRIPTS) not in sys.path:
    sys.path.insert(0, str(YADE_SCRIPTS))
