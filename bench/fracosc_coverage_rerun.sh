#!/bin/sh
# The coverage grid of bench/fracosc_coverage.md, resumable: every fit is appended to the log as it
# finishes and fits already in it are skipped, so running this again continues where it stopped.
# One process at nice 10 (the machine is shared with DEM campaigns). From the repository root:
#   nohup sh bench/fracosc_coverage_rerun.sh > bench/fracosc_coverage_progress.log 2>&1 &
# Order: the partial rows to 100 replicates (the goal), the complete rows to 50, the linearised
# mode (profile=False) to 100, then the complete rows to 100. Progress: wc -l on the log.
set -e
PY=${PY:-.venv/bin/python}
LOG=${LOG:-bench/fracosc_coverage_log.jsonl}
run() { nice -n 10 "$PY" -m bench.fracosc_coverage --rows all --jobs 1 --log "$LOG" "$@"; }
run --replicates 100 --kind partial
run --replicates 50 --kind complete
run --replicates 100 --no-profile
run --replicates 100 --kind complete
