"""The repository's benches: speed, accuracy and coverage tables that `make bench` prints.

fracosc: fracosc_speed (the solver's and the fitter's speed and accuracy), fracosc_coverage (coverage of
the fit's intervals on synthetic records of known truth, its log and the trade table).
The DEM scene: dem_paired (the wet designs against dry Hertz on the same saved fill, full and nearly empty
silo), dem_speed_accuracy (a YADE script: the time step's accuracy and the recorder's cost), dem_cases
(cost and time-step tables from the committed records), dem_threads (two cores: threads or two cases).
The runners: sweep_worker_overhead (dask's own CPU), slurm_overhead (Slurm per case), shear_preshear (the
saved pre-shear). Run from the repository root: `python3 -m bench.<name>` (dem_speed_accuracy:
`yade_scripts/yade-noremote -n -j2 -x bench/dem_speed_accuracy.py`). The scene's modules (params, case_io,
sweep) are found as the analysis finds them: analysis.core.records puts yade_scripts/ on the path.
"""
from pathlib import Path

from analysis.core.records import YADE_SCRIPTS  # noqa: F401  (puts yade_scripts/ on the path: the one place)

REPO = Path(__file__).resolve().parents[1]
