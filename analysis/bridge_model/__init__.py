"""The bridge-model campaign (results/bridge-model), load -> compute -> render:
`load` (a record's design and its row under the classifier, the stop-rule reruns), `cells` (counts per
design and c* K, the pre-registered rule per factor, the K = 1 row), `perturbation` (the vibration question:
seeds fixed in advance, the labelled extension), `alpha_trend` (alpha against bridge strength with fit
quality), `plan` (the next cases as a sweep table), `compute` (the answers and the summary), `render` (its
report, CSV tables and figures) and the command line (`__main__`: `python -m analysis.bridge_model`)."""
