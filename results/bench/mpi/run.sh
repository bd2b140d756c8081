#!/bin/sh
# The exact commands behind results/bench/mpi/README.md (run from the repository root), in the
# order they were run. Shared 2-core machine: every run under nice -n 10; one fill per size.
set -e
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMP_NUM_THREADS=1
OUT=results/bench/mpi
M="yade_scripts/silo_mpi.py --fill-cache .cache/fills-mpi"

# 1. fills (silo.Scene + silo.fill, one process), once per size (these two ran concurrently)
nice -n 10 yade -n -j1 -x $M --scale 1 --particles 3000 --prepare
nice -n 10 yade -n -j1 -x $M --scale 1.5 --particles 10000 --prepare

# 2. S = 1, 3000 spheres. The 12500-step run (rate, 0.25 s) ran concurrently with the
#    2000-step runs, which ran one after the other.
nice -n 10 yade -n -j1 -x $M --scale 1 --particles 3000 --steps 12500 --json $OUT/s1-n3000-r1-12500.json
nice -n 10 yade -n -j1 -x $M --scale 1 --particles 3000 --steps 2000 --json $OUT/s1-n3000-r1-2000.json
for R in 2 3; do       # R = 2 here without yield_when_idle: the master busy-polls (see README)
  nice -n 10 mpiexec --oversubscribe -n $R yade -n -j1 -x $M --scale 1 --particles 3000 --steps 2000 \
      --json $OUT/s1-n3000-r$R-2000.json
done
export OMPI_MCA_mpi_yield_when_idle=1      # from here on: waiting ranks yield the core
nice -n 10 mpiexec --oversubscribe -n 2 yade -n -j1 -x $M --scale 1 --particles 3000 --steps 2000 \
    --json $OUT/s1-n3000-r2-2000-yield.json

# 3. S = 1.5, 10000 spheres (STARTED, then stopped: starved, see README; no JSON): the 10000-step
#    one-process run (rate, 0.2 s) concurrently with the
#    1000-step mpy runs (3 ranks, then 2), then a 1000-step one-process run.
nice -n 10 yade -n -j1 -x $M --scale 1.5 --particles 10000 --steps 10000 --json $OUT/s1.5-n10000-r1-10000.json &
for R in 3 2; do
  nice -n 10 mpiexec --oversubscribe -n $R yade -n -j1 -x $M --scale 1.5 --particles 10000 --steps 1000 \
      --json $OUT/s1.5-n10000-r$R-1000.json
done
wait

# 4. Scholtes trial under mpy (200 spheres, c* = 0.5; scratch fill cache, not committed)
S="yade_scripts/silo_mpi.py --fill-cache /tmp/mf --particles 200 --cstar 0.5 --law scholtes"
nice -n 10 yade -n -j1 -x $S --prepare
nice -n 10 yade -n -j1 -x $S --steps 200 --chunk 100 --json /tmp/sch1.json
nice -n 10 mpiexec --oversubscribe -n 3 yade -n -j1 -x $S --steps 200 --chunk 100 --json /tmp/sch3.json

# 5. Second pass (2026-12-15): dt 4e-5 s (params.DT), fills in a scratch cache, every timed run
#    with the other jobs paused (kill -STOP), ranks 1-3 at 3k / 10k / 30k, then the rates.
export OMPI_MCA_mpi_yield_when_idle=1
M="yade_scripts/silo_mpi.py --fill-cache /work/fills-mpi"
for a in "1 3000" "1.5 10000" "2.15 30000"; do
  set -- $a
  yade -n -j1 -x $M --scale $1 --particles $2 --prepare
done
for a in "1 3000" "1.5 10000" "2.15 30000"; do
  set -- $a
  yade -n -j1 -x $M --scale $1 --particles $2 --steps 1000 --chunk 250 --json $OUT/dt4-s$1-n$2-r1-1000.json
  for R in 2 3; do
    mpiexec --oversubscribe -n $R yade -n -j1 -x $M --scale $1 --particles $2 --steps 1000 --chunk 250 \
        --json $OUT/dt4-s$1-n$2-r$R-1000.json
  done
done
for a in "1.5 10000" "2.15 30000"; do      # rates for Beverloo: 0.25 s simulated, one process
  set -- $a
  yade -n -j1 -x $M --scale $1 --particles $2 --steps 6250 --json $OUT/dt4-s$1-n$2-r1-6250.json
done

# tables
python3 results/bench/mpi/table.py
