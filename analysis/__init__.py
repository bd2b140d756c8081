"""analysis: DEM records + fracosc fits -> Figs. 4-8, results/fits.json, results/report.md.

    python3 -m analysis --results results --figures figures

Modules (compute first, render from what it computed):

* `paper`: the paper's numbers, one place;
* `records`: reader + validation of the case records (results/dem/<case>/, the data contract),
  the one Record type (outcome, K, stall window, law, overrides); tables via yade_scripts/case_io;
* `fitting`: eq. (8) fits and the early warning through fracosc, the fit-cache key;
* `silo_theory`: Janssen / hopper slice / Table 1 / b_crit;
* `bridge_model`: eqs. (3)-(7) as printed and corrected, the bridge-force figure;
* `transition`: the transition over seeds (outcomes, P(arch), T_d, alpha(c*), forecast, dry
  sensitivity, stop rule) into results/transition_summary.json; `python3 -m analysis.transition`;
* `transition_report`: its report sections and figures, from the summary alone;
* `snapshots`: the slice snapshots and the velocity profile from snapshots.npz;
* `figures`: Figs. 4-8, the early-warning and bridge-force figures;
* `report`: results/report.md;
* `shear_plot`: the virtual shear-box figures (calibration.py's results);
* `__main__`: `python3 -m analysis`, everything above in one strict run.
"""

from .alpha import fitting  # noqa: E402,F401  (`from analysis import fitting`: the eq. (8) fits under their old name)
from .core import records  # noqa: E402,F401  (`from analysis import records`: the core's reader under its old name)
