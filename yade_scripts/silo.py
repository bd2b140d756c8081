"""The Fig. 1 silo in YADE, one case: the entry point of the scene package yade_scripts/scene/.

    yade -n -j1 -x yade_scripts/silo.py --cstar 0.25 --out results/dem/cstar-0.25 [options]
    yade-batch -j 2 --job-threads=1 yade_scripts/sweep.table yade_scripts/silo.py

Every option and its default: --help (scene/options.py). The plain-Python part (OPTIONS,
parse_options, validate, run_inputs) imports without YADE: sweep.py and the tests use it.
"""
import os
import sys

# under `yade -x` __file__ is /usr/bin/yade and argv[0] the script; under import, __file__
_SELF = __file__ if __file__.endswith(".py") else sys.argv[0]
HERE = os.path.dirname(os.path.abspath(_SELF))
if HERE not in sys.path:
    sys.path.insert(0, HERE)
from scene import REPO  # noqa: E402,F401  (the folder is put on the path just above)
from scene.options import OPTIONS, read_options, validate  # noqa: E402,F401
from scene.spec import resolve, run_inputs  # noqa: E402,F401
from scene.run import main, run_case  # noqa: E402,F401


def parse_options(argv):
    """Options of a case (command line or yade-batch table), checked by this module's validate
    (sweep.py replaces it on its private copy of this module to check without --out)."""
    opts = read_options(argv)
    validate(opts)
    return opts


if __name__ == "__main__":
    main(sys.argv[1:])
