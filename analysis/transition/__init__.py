"""The transition over many seeds: loading the campaign (`load`), every statistic of the summary
(`compute`), its report sections and figures (`render`, from the summary alone) and the command
line (`__main__`: `python3 -m analysis.transition`)."""
from .load import planned_cases, planned_cells  # noqa: F401  (the campaign's plan, read by the table tests)
