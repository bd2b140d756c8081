"""Jenike against the DEM: the flow-function and b_crit procedure (`theory`), the shear and outlet
records read into the comparison (`compute`), its report and figure (`render`), the command line
(`__main__`: `python -m analysis.jenike`) and the virtual shear-box plots (`shear_plot`)."""
