"""The repository's benches: speed and coverage tables that `make bench` prints.

fracosc_speed (the solver's and the fitter's speed and accuracy), fracosc_coverage (coverage of
the fit's intervals on synthetic records of known truth, its log and the trade table). Run from
the repository root: `python3 -m bench.fracosc_speed`, `python3 -m bench.fracosc_coverage`.
"""
