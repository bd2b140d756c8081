"""A small wet-wall silo discharged with silo.py's own scene at one --wall-bridge-every K: the record (mass in
the silo against time) with the standing sphere-wall bridges at every record frame (0.01 s), the outcome, the
times of the first 10 / 50 / 90 % of the mass out, and the CPU of the discharge.

    yade_scripts/yade-noremote -n -j1 -x results/bridge/wall_bridge_every_silo.py OUT.json <silo.py options>

e.g. OUT.json --particles 400 --seed 7 --cstar 0.75 --force-factor 14 --law viscel-cap --walls wet --t-max 2
--wall-bridge-every 10 (the options must include --walls wet). results/bridge/wall_bridge_every.md runs it
at K = 1, 5, 10, 25 and three seeds at K = 1."""
import json
import sys
import time

import silo
from scene.fill import Scene, fill
from scene.run import discharge
from scene.spec import resolve


class BridgeFrames:
    """discharge()'s snapshots hook: the time (s), the fraction of the mass out and the standing wall
    bridges at every record frame."""

    def __init__(self, engine):
        self.engine, self.rows = engine, []

    def __call__(self, t, out_fraction, pos, rad, vel):
        self.rows.append((round(t, 6), float(out_fraction), self.engine.count()))

    def frame(self, *args):
        pass


def first_time(rows, fraction):
    """The first record time (s) with at least `fraction` of the mass out, or None."""
    return next((t for t, out, _ in rows if out >= fraction), None)


def main(argv):
    if len(argv) < 2 or "--walls" not in argv:
        sys.exit("wall_bridge_every_silo.py: usage: OUT.json <silo.py options with --walls wet>")
    out_path, opts = argv[0], silo.parse_options(argv[1:] + ["--out", argv[0] + ".case", "--force"])
    spec = resolve(opts)
    scene = Scene(spec)
    fill(scene)
    frames = BridgeFrames(scene.wall_bridges)
    cpu0 = time.process_time()
    _, outcome, _ = discharge(scene, record=True, progress_every=1e12, snapshots=frames)
    res = {"options": {k: v for k, v in vars(opts).items() if k not in ("out", "force", "fill_cache")},
           "outcome": outcome, "discharge_cpu_s": round(time.process_time() - cpu0, 2),
           "fill_made": scene.fill_made, "wall_bridges_counts": {"formed": scene.wall_bridges.formed,
                                                                 "ruptured": scene.wall_bridges.ruptured},
           **{f"t{int(100 * f)}_s": first_time(frames.rows, f) for f in (0.1, 0.5, 0.9)},
           "rows": {"t_s": [r[0] for r in frames.rows], "mass_out_fraction": [round(r[1], 6) for r in frames.rows],
                    "wall_bridges": [r[2] for r in frames.rows]}}
    print(json.dumps({k: v for k, v in res.items() if k != "rows"}), flush=True)
    with open(out_path, "w") as fh:
        json.dump(res, fh, indent=1)


main(sys.argv[1:])
