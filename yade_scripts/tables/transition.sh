#!/bin/sh
# The transition campaign in its planned order: each stage adds a seed to one part,
# so a campaign stopped early still covers the regime map, the dry sensitivity and K = 1.
# Complete cases are skipped, so rerunning this resumes it. Extra arguments go to every run
# (e.g. --workers 2, or --scheduler tcp://host:8786; see yade_scripts/SWEEP.md). OUT_ROOT (default
# results) is where results/transition and results/dry-sensitivity go.
set -e
cd "$(dirname "$0")/../.."
OUT_ROOT=${OUT_ROOT:-results}
PY=${PY:-.venv/bin/python}
for t in transition-map-core-s1 transition-band-s1 transition-K1-3c dry-sensitivity-s1 transition-band-K15-c0.75 transition-K1-s2 \
         transition-band-s2 transition-map-core-s2 transition-K1-s3 dry-sensitivity-s2 transition-band-s3 \
         transition-K1-s4 transition-K1-s5 transition-map-core-s3 transition-K1-s1 transition-map-extra-s1 transition-stoprule transition-band-K15-edges; do
  case $t in dry-*) out=$OUT_ROOT/dry-sensitivity ;; *) out=$OUT_ROOT/transition ;; esac
  $PY yade_scripts/sweep.py run yade_scripts/tables/$t.table --out $out --accept-stale "$@"
done
