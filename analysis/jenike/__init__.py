"""Jenike against the DEM: the flow-function and b_crit procedure (`theory`), the shear-box materials and
their known answers (`materials`), the outlet campaign's records and the DEM's critical outlet (`outlets`),
the comparison per c* K and per design (`compute`), its report and figure (`render`), the command line
(`__main__`: `python -m analysis.jenike`) and the virtual shear-box plots (`shear_plot`)."""
