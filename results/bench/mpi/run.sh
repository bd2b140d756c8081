#!/bin/sh
# The exact commands behind results/bench/mpi/README.md (run from the repository root).
# Shared 2-core machine: every run under nice -n 10; one fill per size (.cache/fills-mpi).
set -e
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMP_NUM_THREADS=1
FC=.cache/fills-mpi
OUT=results/bench/mpi
M="yade_scripts/silo_mpi.py --fill-cache $FC"
# fills (silo.Scene + silo.fill), once per size
nice -n 10 yade -n -j1 -x $M --scale 1 --particles 3000 --prepare
nice -n 10 yade -n -j1 -x $M --scale 1.5 --particles 10000 --prepare
# S = 1, 3000 spheres: one process, 0.25 s (rate from 0.1 s on) and 2000 steps; mpy 2 and 3 ranks, 2000 steps
nice -n 10 yade -n -j1 -x $M --scale 1 --particles 3000 --steps 12500 --json $OUT/s1-n3000-r1-12500.json
nice -n 10 yade -n -j1 -x $M --scale 1 --particles 3000 --steps 2000 --json $OUT/s1-n3000-r1-2000.json
for R in 2 3; do
  nice -n 10 mpiexec --oversubscribe -n $R yade -n -j1 -x $M --scale 1 --particles 3000 --steps 2000 \
      --json $OUT/s1-n3000-r$R-2000.json
done
