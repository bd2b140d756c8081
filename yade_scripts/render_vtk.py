"""Render a `silo.py --vtk` series with ParaView, by exactly the README's steps, to one PNG per frame.

    python3 yade_scripts/render_vtk.py SERIES_DIR --out PNG [--frame N|last|all ...]   (own Xvfb + pvbatch)
    xvfb-run -a -s "-screen 0 1280x1024x24 -noreset" pvbatch yade_scripts/render_vtk.py SERIES_DIR --out PNG

The steps (README, "See it in ParaView"): open the sphere series silo-spheres.<iteration>.vtu;
Glyph, Glyph Type Sphere, no orientation array, Scale Array `radii`, Scale Factor 2 (the sphere
glyph has radius 0.5, so a glyph's radius is the sphere's radius, m), Glyph Mode All Points;
colour by `linVelVec` Magnitude (m/s; one range [0, vmax] for every frame); open the facet
series silo-facets.<iteration>.vtu as a second series at Opacity 0.3. The camera is fixed on the
silo: looking along +y at the middle of the facets' bounding box, parallel projection, the view
height --view-height m (default 1.1 x the silo's height), so a picture has H / view-height
pixels per metre. ParaView's other settings stay at their defaults (background, colour map).

Frames are indexed 0..n-1 in iteration order (`last` = n-1); with more than one frame, PNG's
name gets the frame index: out.png -> out.0003.png. An existing PNG is kept unless --force.

Run with python3, the script checks its arguments, starts an Xvfb of its own and re-runs itself
under pvbatch (`pvbatch --force-offscreen-rendering` aborts in Debian's build: no offscreen
backend). Why a start aborts now and then ("bad X server connection", SIGABRT, in the
rendering-capability probe vtkXOpenGLRenderWindow::CreateAWindow): an X server started without
-noreset resets whenever its last client disconnects, and a connection made during the reset
fails. It shows under load (3 concurrent starts here: 4 aborts in 6; with -noreset, none in 9).
`xvfb-run -a` without `-s "... -noreset"` has it too, and two xvfb-run -a started at once can
also pick the same display number. So the own server runs with -noreset on a display it picks
itself (-displayfd), and if pvbatch still cannot use it the script says so and retries once.
"""
import argparse
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

IN_PVBATCH = "RENDER_VTK_IN_PVBATCH"
X_ABORT = "bad X server connection"


def series(folder, name):
    """The files of one VTKRecorder series, in iteration order."""
    files = [p for p in Path(folder).glob(f"{name}.*.vtu") if re.fullmatch(rf"{name}\.\d+\.vtu", p.name)]
    return sorted(files, key=lambda p: int(p.name.split(".")[1]))


def parse(argv):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("series", help="folder of silo.py --vtk (silo-spheres.*.vtu, silo-facets.*.vtu)")
    p.add_argument("--out", required=True, help="PNG to write (frame index added when several frames)")
    p.add_argument("--frame", action="append", default=None,
                   help="frame index N (0 = first), 'last' or 'all'; repeatable (default: last)")
    p.add_argument("--size", default="500x1000", help="picture width x height, pixels (default 500x1000)")
    p.add_argument("--view-height", type=float, default=None,
                   help="height of the view, m (parallel projection; default 1.1 x the silo's height)")
    p.add_argument("--vmax", type=float, default=None,
                   help="top of the colour range of |linVelVec|, m/s (default: the largest over the series)")
    p.add_argument("--force", action="store_true", help="replace existing PNGs")
    args = p.parse_args(argv)
    spheres, facets = series(args.series, "silo-spheres"), series(args.series, "silo-facets")
    if not spheres:
        p.error(f"{args.series}: no silo-spheres.<iteration>.vtu (write them with silo.py --vtk {args.series})")
    if len(facets) != len(spheres):
        p.error(f"{args.series}: {len(spheres)} sphere files but {len(facets)} facet files (silo-facets.*.vtu)")
    frames = []
    for f in args.frame or ["last"]:
        if f == "all":
            frames += range(len(spheres))
        elif f == "last":
            frames.append(len(spheres) - 1)
        elif re.fullmatch(r"-?\d+", f) and -len(spheres) <= int(f) < len(spheres):
            frames.append(int(f) % len(spheres))
        else:
            p.error(f"--frame must be an index in [0, {len(spheres) - 1}], 'last' or 'all', got {f!r}")
    args.frames = sorted(set(frames))
    m = re.fullmatch(r"(\d+)x(\d+)", args.size)
    if not m or not (16 <= int(m[1]) <= 8192 and 16 <= int(m[2]) <= 8192):
        p.error(f"--size must be WxH with 16 <= W, H <= 8192 pixels, got {args.size!r}")
    args.wh = (int(m[1]), int(m[2]))
    for name in ("view_height", "vmax"):
        v = getattr(args, name)
        if v is not None and not (math.isfinite(v) and v > 0):
            p.error(f"--{name.replace('_', '-')} must be > 0, got {v}")
    out = Path(args.out)
    if out.suffix.lower() != ".png":
        p.error(f"--out must name a .png file, got {args.out!r}")
    args.pngs = {i: out if len(args.frames) == 1 else out.with_name(f"{out.stem}.{i:04d}{out.suffix}")
                 for i in args.frames}
    existing = [str(png) for png in args.pngs.values() if png.exists()]
    if existing and not args.force:
        p.error(f"{existing[0]} exists (give --force to replace it)")
    if not out.parent.is_dir():
        p.error(f"--out: folder {out.parent} does not exist")
    args.spheres, args.facets = spheres, facets
    return args


# ----------------------------------------------------------------------------- under pvbatch
def paraview_version():
    from paraview import servermanager
    return servermanager.vtkSMProxyManager.GetParaViewSourceVersion().split()[-1]


def render(args):
    """The README's steps in paraview.simple; one PNG per requested frame."""
    from paraview import simple as pv
    pv._DisableFirstRenderCameraReset()
    view = pv.GetActiveViewOrCreate("RenderView")
    view.ViewSize = list(args.wh)
    view.OrientationAxesVisibility = 0

    # 1. the sphere series
    spheres = pv.XMLUnstructuredGridReader(registrationName="silo-spheres", FileName=[str(f) for f in args.spheres])
    # 2. Glyph Sphere scaled by radii x 2 (the glyph source's radius is 0.5), every point
    glyph = pv.Glyph(registrationName="Glyph", Input=spheres, GlyphType="Sphere")
    glyph.OrientationArray = ["POINTS", "No orientation array"]
    glyph.ScaleArray = ["POINTS", "radii"]
    glyph.ScaleFactor = 2.0
    glyph.GlyphMode = "All Points"
    gd = pv.Show(glyph, view)
    pv.ColorBy(gd, ("POINTS", "linVelVec", "Magnitude"))
    # 3. the facet series, Opacity 0.3
    facets = pv.XMLUnstructuredGridReader(registrationName="silo-facets", FileName=[str(f) for f in args.facets])
    fd = pv.Show(facets, view)
    fd.Opacity = 0.3

    times = list(spheres.TimestepValues) if len(args.spheres) > 1 else [0.0]
    vmax = args.vmax
    if vmax is None:                       # one colour range for the whole series
        vmax = 0.0
        for t in times:
            spheres.UpdatePipeline(t)
            vmax = max(vmax, spheres.PointData["linVelVec"].GetRange(-1)[1])
        vmax = vmax or 1.0
    lut = pv.GetColorTransferFunction("linVelVec")
    lut.VectorMode = "Magnitude"
    lut.RescaleTransferFunction(0.0, vmax)
    lut.AutomaticRescaleRangeMode = "Never"
    bar = pv.GetScalarBar(lut, view)
    bar.Title, bar.ComponentTitle = "|linVelVec|", "(m/s)"
    gd.SetScalarBarVisibility(view, True)

    facets.UpdatePipeline(times[0])        # the walls do not move: one camera for every frame
    x0, x1, y0, y1, z0, z1 = facets.GetDataInformation().GetBounds()
    height = args.view_height or 1.1 * (z1 - z0)
    cam = view.GetActiveCamera()
    centre = [(x0 + x1) / 2, (y0 + y1) / 2, (z0 + z1) / 2]
    view.CameraParallelProjection = 1
    view.CameraFocalPoint = centre
    view.CameraPosition = [centre[0], centre[1] - 10 * height, centre[2]]
    view.CameraViewUp = [0.0, 0.0, 1.0]
    view.CameraParallelScale = height / 2
    cam.SetClippingRange(9 * height, 11 * height)
    px_per_m = args.wh[1] / height
    print(f"render_vtk: ParaView {paraview_version()}; silo facets x [{x0:.4f}, {x1:.4f}] z [{z0:.4f}, {z1:.4f}] m; "
          f"camera along +y at ({centre[0]:.4f}, {centre[2]:.4f}), view height {height:.4f} m = "
          f"{px_per_m:.1f} px/m; |linVelVec| colour range [0, {vmax:.4g}] m/s", flush=True)
    for i in args.frames:
        view.ViewTime = times[i]
        spheres.UpdatePipeline(times[i])
        pv.Render(view)
        png = args.pngs[i]
        tmp = png.with_name(f".{png.stem}.tmp{os.getpid()}.png")
        pv.SaveScreenshot(str(tmp), view, ImageResolution=list(args.wh))
        os.replace(tmp, png)               # never a half-written picture under the final name
        n = int(spheres.GetDataInformation().GetNumberOfPoints())
        print(f"render_vtk: wrote {png} (frame {i} of 0..{len(times) - 1}, {args.spheres[i].name}, {n} spheres)",
              flush=True)
    for proxy in (glyph, spheres, facets, view):   # pvbatch's own teardown of a live pipeline segfaults
        pv.Delete(proxy)                            # (5.11.0 on Xvfb, exit 139 after the pictures)


# ----------------------------------------------------------------------------- launcher (plain python3)
def start_xvfb(w, h):
    """(Xvfb process, display) of a new X server on a display it picks itself."""
    r, wfd = os.pipe()
    proc = subprocess.Popen(["Xvfb", "-displayfd", str(wfd), "-screen", "0", f"{max(w, 1280)}x{max(h, 1024)}x24",
                             "-nolisten", "tcp", "-noreset"], pass_fds=(wfd,), stdin=subprocess.DEVNULL,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    os.close(wfd)
    num = b""
    with os.fdopen(r, "rb") as f:
        while not num.endswith(b"\n"):
            c = f.read(1)
            if not c:
                break
            num += c
    if not num.strip().isdigit():
        err = proc.communicate(timeout=10)[1].decode(errors="replace").strip().splitlines()
        raise SystemExit(f"render_vtk.py: Xvfb did not start ({err[-1] if err else 'no message'})")
    return proc, ":" + num.decode().strip()


def launch(argv, args):
    """Run this script under pvbatch on an Xvfb of its own; one retry if pvbatch cannot use the display."""
    missing = [b for b in ("pvbatch", "Xvfb") if shutil.which(b) is None]
    if missing:
        print(f"render_vtk.py: {' and '.join(missing)} not found: install paraview python3-paraview xvfb "
              f"(make paraview-setup)", file=sys.stderr)
        return 1
    for attempt in (1, 2):
        xvfb, display = start_xvfb(*args.wh)
        try:
            with tempfile.TemporaryFile("w+") as err:
                proc = subprocess.run(["pvbatch", str(Path(__file__).resolve()), *argv], stderr=err,
                                      env=dict(os.environ, DISPLAY=display, **{IN_PVBATCH: "1"}))
                err.seek(0)
                text = err.read()
        finally:
            alive = xvfb.poll() is None
            xvfb.terminate()
            xerr = xvfb.communicate(timeout=30)[1].decode(errors="replace").strip().splitlines()
        if proc.returncode == 0:
            return 0
        if X_ABORT in text and attempt == 1:
            print(f"render_vtk.py: pvbatch could not use X display {display} ({X_ABORT}, exit {proc.returncode}; "
                  f"Xvfb {'running' if alive else 'had exited'}{': ' + xerr[-1] if xerr else ''}); "
                  f"retrying once on a new Xvfb", file=sys.stderr)
            continue
        lines = [x for x in text.splitlines() if x.strip() and "Stack trace" not in x]
        sys.stderr.write(text[-4000:])
        print(f"render_vtk.py: pvbatch exited {proc.returncode}"
              + (f": {lines[0].strip()[:300]}" if lines else ""), file=sys.stderr)
        return 1
    return 1


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    args = parse(argv)
    try:
        import paraview.simple  # noqa: F401  (pvbatch / pvpython)
    except ImportError:
        return launch(argv, args)
    if not os.environ.get("DISPLAY"):
        print("render_vtk.py: no X display (pvbatch --force-offscreen-rendering aborts in Debian's build): "
              "run it with python3, which starts its own Xvfb, or under xvfb-run -a pvbatch", file=sys.stderr)
        return 1
    render(args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
