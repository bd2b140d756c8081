"""The Fig. 1 silo scene of silo.py, by concern (plain-Python importable: YADE is imported inside functions).

    options   the option set of a case (command line and yade-batch tables), its checks
    spec      the case resolved once from its options: a frozen CaseSpec every part reads, its inputs
    geometry  walls, lock and fill lattice of the silo at scale S
    laws      the contact laws switched on after the fill: bridges, friction, damping, vibration
    fill      the saved fill (one per fill key), the Scene built from it, settle and re-settle
    measures  free surface h, arch test, wall stress, snapshots, the leaving clock
    record    the case folder: lock, skip or replace, provenance
    run       the discharge loop, one case from options to files, main
    files     disk checks and atomic writes shared by all of them

Imports run one way, no circle: files, geometry, laws, measures <- fill; files, geometry <- options
<- spec, record; all of them <- run. Nothing here imports silo.py.
"""
import os

HERE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))   # yade_scripts/
REPO = os.path.dirname(HERE)
