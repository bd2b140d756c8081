"""The study's answer on one page: every number a fact read back from its source (`page`), and the
command line (`__main__`: `python -m analysis.findings`)."""
