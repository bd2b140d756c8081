"""Census of the standing sphere-wall bridges of a wet-wall silo (made for the paired bench's VW design):
after the re-settle and after --t-max of discharge, how many bridges stand, how many of them overlap the
wall (gap <= 0: the engine pulls with the contact value F(0), YADE's ViscElCap bridge would give none), and
their summed pull (N).

    yade_scripts/yade-noremote -n -j1 -x results/bridge/sphere_plane_census_vw.py OUT.json <silo.py options>

e.g. OUT.json --particles 3000 --seed 1 --threads 1 --cstar 0.75 --force-factor 14 --law viscel-cap
--walls wet --t-max 0.3 --fill-cache DIR (the options must include --walls wet)."""
import json
import sys

import numpy as np

import silo
from scene.fill import Scene, fill
from scene.run import discharge
from scene.spec import resolve


def census(engine):
    """{t, bridges, overlapping, pull_total_N, pull_overlapping_N, spheres} of a WallBridges engine now."""
    from yade import O
    every = np.arange(len(engine.ids))
    gaps, _ = engine.walls.gaps(engine._positions(every), engine.radius)
    rows, cols = np.nonzero(engine.bridged)
    g = gaps[rows, cols]
    f = engine._force_of(g, rows)
    at_overlap = g <= 0
    return {"t": O.time, "bridges": int(len(g)), "overlapping": int(at_overlap.sum()),
            "pull_total_N": float(f.sum()), "pull_overlapping_N": float(f[at_overlap].sum()),
            "spheres": len(engine.ids)}


def main(argv):
    if len(argv) < 2 or "--walls" not in argv:
        sys.exit("sphere_plane_census_vw.py: usage: OUT.json <silo.py options with --walls wet>")
    out_path, opts = argv[0], silo.parse_options(argv[1:] + ["--out", argv[0] + ".case", "--force"])
    scene = Scene(resolve(opts))
    fill(scene)
    states = [census(scene.wall_bridges)]
    discharge(scene, record=True, progress_every=1e12)
    states.append(census(scene.wall_bridges))
    print(states, flush=True)
    with open(out_path, "w") as fh:
        json.dump(states, fh, indent=1)


main(sys.argv[1:])
