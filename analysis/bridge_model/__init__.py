"""The bridge-model campaign (results/bridge-model): the designs' records, cells and verdicts
(`compute`), its report and figures (`render`) and the command line (`__main__`:
`python -m analysis.bridge_model`)."""
