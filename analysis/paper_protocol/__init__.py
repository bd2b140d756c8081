"""The paper's own protocol (results/paper-protocol/README.md): the calibration K_b (c* = 1 is the force
that blocks) read from the records (`kb`), and the next cases it asks for as sweep tables (`__main__`:
`python -m analysis.paper_protocol --plan`)."""
