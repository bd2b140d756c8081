"""The c* sweep of results/dem against the paper: Figs. 4-8, the early warning, Table 1 and the
bridge-force figure (`figures`), the liquid bridge of eqs. (3)-(7) (`bridge_force`), the slice
snapshots and velocity profile (`snapshots`), the sweep's report results/dem/report.md (`report`, its
grouped notes `notes`) and the index results/report.md (`index`). Its entry is
analysis/__main__.py (`python3 -m analysis`), which also runs the transition study into the report."""
