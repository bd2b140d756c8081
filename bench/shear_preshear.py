"""What the saved pre-shear buys and costs: prints a table.

    .venv/bin/python -m bench.shear_preshear [--box-mm 40] [--out .cache/bench/preshear]

One yield locus (three failure loads of one consolidation) of the dry packing in a small box, twice: each
test with its own pre-shear (--preshear-cache '') and with the saved one (shear_box.py's default). The
table gives each test's wall time and failure peak, and the peak's relative difference between the two.
Every test is rerun into a fresh folder under --out.
"""
import argparse
import json
import shutil
import subprocess
import sys
from pathlib import Path

import case_io  # noqa: E402  (yade_scripts/, on the path by bench/__init__.py)
from bench import REPO
FRACTIONS = (0.25, 0.5, 0.75)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--box-mm", type=float, default=40.0)
    p.add_argument("--preshear-kg", type=float, default=2.0)
    p.add_argument("--out", default=str(REPO / ".cache" / "bench" / "preshear"))
    p.add_argument("--yade", default=" ".join(case_io.yade_command()))
    a = p.parse_args(argv)
    out = Path(a.out)
    shutil.rmtree(out, ignore_errors=True)
    common = ["--cstar", "0", "--preshear-kg", str(a.preshear_kg), "--preshear-mm", "5", "--box-mm", str(a.box_mm),
              "--height-mm", "30", "--travel-mm", "4"]
    rows = {}
    for mode, cache in (("own pre-shear", ""), ("saved pre-shear", str(out / "cache"))):
        for f in FRACTIONS:
            load = round(f * a.preshear_kg, 4)
            folder = out / mode.replace(" ", "-") / f"load-{load:g}kg"
            cmd = [a.yade, "-n", "-j1", "-x", str(REPO / "yade_scripts" / "shear_box.py"), *common,
                   "--load-kg", str(load), "--out", str(folder), "--preshear-cache", cache]
            proc = subprocess.run(cmd, capture_output=True, text=True)
            if proc.returncode != 0:
                sys.exit(f"bench_preshear: {' '.join(cmd)} failed:\n{proc.stdout[-2000:]}{proc.stderr[-2000:]}")
            meta = json.loads((folder / "meta.json").read_text())
            rows[(mode, load)] = (meta["wall_s"], meta["tau_peak_Pa"])
    print(f"one yield locus of the dry packing, {a.box_mm:g} mm box, pre-shear {a.preshear_kg:g} kg")
    print(f"{'failure load (kg)':>18} {'own: wall (s)':>14} {'saved: wall (s)':>16} {'peak (Pa)':>10} "
          f"{'peak difference':>16}")
    for f in FRACTIONS:
        load = round(f * a.preshear_kg, 4)
        (w0, t0), (w1, t1) = rows[("own pre-shear", load)], rows[("saved pre-shear", load)]
        print(f"{load:18g} {w0:14.1f} {w1:16.1f} {t0:10.1f} {(t1 - t0) / t0:16.2e}")
    total = [sum(rows[(m, round(f * a.preshear_kg, 4))][0] for f in FRACTIONS)
             for m in ("own pre-shear", "saved pre-shear")]
    print(f"{'locus':>18} {total[0]:14.1f} {total[1]:16.1f}   (saved / own = {total[1] / total[0]:.2f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
