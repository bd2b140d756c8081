#!/bin/sh
# The bridge-model campaign (results/bridge-model/README.md) in its planned order; each table is a stage.
# Complete cases are skipped (also those made by earlier scene code: --accept-stale), so rerunning this resumes it. Extra arguments go to every run
# (e.g. --workers 2, or --scheduler tcp://host:8786; see yade_scripts/SWEEP.md). OUT_ROOT (default results).
set -e
cd "$(dirname "$0")/../.."
OUT_ROOT=${OUT_ROOT:-results}
PY=${PY:-.venv/bin/python}
STAGES=${STAGES:-$(ls yade_scripts/tables/bridge-model-*.table | sort -V | sed 's|.*/||; s|\.table$||')}
for t in $STAGES; do
  $PY yade_scripts/sweep.py run yade_scripts/tables/$t.table --out $OUT_ROOT/bridge-model --accept-stale "$@"
done
