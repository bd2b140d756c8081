"""analysis: DEM records + fracosc fits -> figures, JSON summaries and reports, one package per study
over a shared core. Each study flows load -> compute -> summary (JSON) -> render; its __main__ is the
only module that imports both its compute and its render modules (tests/test_import_graph.py).

* `core`: the paper's numbers (`paper`), its silo theory (`silo_theory`), the records reader
  (`records`: the data contract, and the one place that puts yade_scripts/ on the path for
  case_io), statistics (`stats`), atomic writes and JSON (`output`), figure saving (`figure`, the
  only core module that imports matplotlib), formatting (`text`) and the study command line (`cli`);
* `alpha`: the observable of eq. (8) (`observable`), the fits and their cache key (`fitting`), alpha
  and beta* per observable and window (`observables`), their report section and figure (`render`);
* `sweep`: the c* sweep of results/dem against the paper (Figs. 4-8, Table 1, the bridge force of
  eqs. (3)-(7), snapshots) into results/fits.json and results/report.md; entry `python3 -m analysis`
  (this package's __main__.py), which also runs the transition study into the report;
* `transition`: the transition over seeds into results/transition_summary.json;
  `python3 -m analysis.transition`;
* `bridge_model`: the bridge-model campaign; `python3 -m analysis.bridge_model`;
* `jenike`: Jenike's flow functions and b_crit against the DEM, the shear-box plots;
  `python3 -m analysis.jenike`;
* `findings`: the claims table, results/FINDINGS.md, figures/fig_answer.png and the README's summary line
  from the summaries; `python3 -m analysis.findings`.
"""
