#!/bin/sh
# The transition campaign (issue 12) in its planned order: each block adds seeds to every part,
# so a campaign stopped early still covers K = 1, the regime map and the dry sensitivity.
# Complete cases are skipped, so rerunning this resumes it. Extra arguments go to every run
# (e.g. --workers 2, --scheduler tcp://host:8786).
set -e
cd "$(dirname "$0")/../.."
PY=${PY:-.venv/bin/python}
for t in transition-K1-s2-3 transition-map-s1; do
  $PY yade_scripts/sweep.py run yade_scripts/tables/$t.table --out results/transition "$@"
done
$PY yade_scripts/sweep.py run yade_scripts/tables/dry-sensitivity.table --out results/dry-sensitivity "$@"
for t in transition-K1-s4-5 transition-map-s2 transition-K1-s1 transition-map-s3; do
  $PY yade_scripts/sweep.py run yade_scripts/tables/$t.table --out results/transition "$@"
done
