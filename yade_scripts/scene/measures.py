"""What a case measures: the free surface h, the arch test, the Fig. 5 wall stress, the snapshots and
the leaving clock (SI units)."""

import numpy as np

import params
from scene.geometry import column_floor


def spheres_state(ids):
    """Arrays (pos (n,3), radius, mass, vel (n,3)) of the existing spheres in ids."""
    from yade import O
    bodies = [O.bodies[i] for i in ids]
    bodies = [b for b in bodies if b is not None]
    if not bodies:
        z3 = np.zeros((0, 3))
        return z3, np.zeros(0), np.zeros(0), z3, []
    pos = np.array([tuple(b.state.pos) for b in bodies])
    vel = np.array([tuple(b.state.vel) for b in bodies])
    rad = np.array([b.shape.radius for b in bodies])
    mass = np.array([b.state.mass for b in bodies])
    return pos, rad, mass, vel, [b.id for b in bodies]


def free_surface_height(pos, rad, grid=params.SURFACE_GRID, width=params.SECTION_W,
                        hopper=params.HOPPER_DEFAULT, outlet=params.OUTLET_W, scale=1.0):
    """Height h (m) of the bed's free surface above the outlet plane.

    THE estimator of the project: the section is cut into grid x grid vertical columns.
    In each column the spheres in the silo (z > 0) are taken bottom-up from the column's
    floor (the hopper wall under the column's centre, or the outlet plane); the local
    surface is the top of the CONTIGUOUS stack: the walk stops at the first vertical gap
    wider than SURFACE_GAP (a sphere diameter), so spheres stuck to the walls above a
    drained bed, or one in flight, are not the surface. A column whose lowest sphere is
    more than SURFACE_GAP above its floor holds no bed. h is the MEDIAN over the columns
    that hold bed: robust to a bouncing sphere, and for a funnel-flow crater the typical
    surface between rim and crater, not the rim (a naive max) or a value dragged down by
    empty wall columns (a mean). 0 when no column holds bed.
    """
    inside = pos[:, 2] > 0.0
    if not np.any(inside):
        return 0.0
    width = scale * width                                  # the scaled silo (scale: --scale)
    p, r = pos[inside], rad[inside]
    cell = np.clip(((p[:, :2] + 0.5 * width) / width * grid).astype(int), 0, grid - 1)
    centres = (np.arange(grid) + 0.5) / grid * width - 0.5 * width
    gap = params.SURFACE_GAP
    tops = []
    for cx in range(grid):
        for cy in range(grid):
            sel = (cell[:, 0] == cx) & (cell[:, 1] == cy)
            if not np.any(sel):
                continue
            order = np.argsort(p[sel, 2] - r[sel])
            bottom, top = (p[sel, 2] - r[sel])[order], (p[sel, 2] + r[sel])[order]
            reach = float(column_floor(centres[cx], centres[cy], hopper, outlet, scale))
            surface = None
            for b, t in zip(bottom, top):
                if b > reach + gap:
                    break                                  # a gap: the stack ends below it
                reach = max(reach, t)
                surface = t if surface is None else max(surface, t)
            if surface is not None:                        # None: nothing rests on the floor
                tops.append(surface)
    return float(np.median(tops)) if tops else 0.0


def arched(pos, rad, outlet=params.OUTLET_W, scale=1.0):
    """True when spheres stand over the outlet away from the walls: at least ARCH_MIN_CORE
    centres inside the core |x|, |y| < outlet/2 - d_max (a sphere touching a hopper wall
    never has its centre there), i.e. a bed or an arch spans the outlet, not a wall residue."""
    inside = pos[:, 2] > 0.0
    core = 0.5 * scale * outlet - params.d_range()[1]
    in_core = inside & (np.abs(pos[:, 0]) < core) & (np.abs(pos[:, 1]) < core)
    return int(np.sum(in_core)) >= params.ARCH_MIN_CORE


def rms_speed(vel):
    return float(np.sqrt(np.mean(np.sum(vel ** 2, axis=1)))) if len(vel) else 0.0


class Overlaps:
    """The overlaps of the touching contacts (sphere-sphere and sphere-wall, YADE's ScGeom
    penetrationDepth > 0) relative to d63, sampled at the opening and every OVERLAP_EVERY record
    frames: how far the contacts are from the rigid grains the laws assume (softer ones, --e-scale,
    overlap more; the constant-volume law gives no bridge force while spheres overlap)."""

    def __init__(self):
        self.means, self.maxima = [], []

    def sample(self):
        from yade import O
        depth = np.array([i.geom.penetrationDepth for i in O.interactions if i.isReal])
        depth = depth[depth > 0.0] / params.D63_M
        if depth.size:
            self.means.append(float(depth.mean()))
            self.maxima.append(float(depth.max()))

    def summary(self):
        """{opening_mean, opening_max, mean, max, samples}: the first sample and over all (rounded), or None."""
        if not self.means:
            return None
        return {"opening_mean": round(self.means[0], 7), "opening_max": round(self.maxima[0], 6),
                "mean": round(float(np.mean(self.means)), 7), "max": round(max(self.maxima), 6),
                "samples": len(self.means)}


def wall_stress_sample(walls):
    """Per-facet inward normal stress (Pa) now: -(F . n_in) / area, F the force on the facet."""
    from yade import O
    return np.array([-np.dot(np.array(tuple(O.forces.f(fid))), n) / area for fid, _, _, n, area in walls])


class WallStressSampler:
    """Fig. 5 wall stress sampled inside the run loop: a labelled PyRunner every
    WALL_STRESS_EVERY steps calls this object while w0 <= t <= w1 (t from the opening at
    t_open), so the discharge needs no O.run restarts. The PyRunner's command names the
    object NAME, which the caller puts in __main__ (where YADE evaluates PyRunner commands)."""

    NAME = "_silo_wall_stress_sampler"

    def __init__(self, walls, t_open, w0, w1):
        from yade import O
        from yade.wrapper import PyRunner
        self.walls, self.t_open, self.w0, self.w1, self.samples = walls, t_open, w0, w1, []
        self.runner = PyRunner(iterPeriod=params.WALL_STRESS_EVERY, command=f"{self.NAME}()",
                               label="wall_stress")
        O.engines = O.engines + [self.runner]

    def __call__(self):
        from yade import O
        if self.w0 <= O.time - self.t_open <= self.w1 + 1e-12:
            self.samples.append(wall_stress_sample(self.walls))


def wall_stress_profile(walls, samples, scale=1.0):
    """Rows (z_m, sigma_n_Pa, area_m2): time-averaged stress, area-weighted per height bin."""
    mean = np.mean(samples, axis=0)
    bins = {}
    for (fid, z0, z1, n, area), s in zip(walls, mean):
        if z1 > scale * params.H_TOTAL + 1e-9:
            continue
        b = bins.setdefault(round(0.5 * (z0 + z1), 6), [0.0, 0.0])
        b[0] += s * area
        b[1] += area
    return [(z, f / a, a) for z, (f, a) in sorted(bins.items())]


class Snapshots:
    """What a reader needs to SEE a case (snapshots, velocity profile), collected from the discharge loop's own
    record frames (no extra steps): the spheres of the slice |y| < SNAPSHOT_SLICE (x, y, z,
    radius, speed, v_z) at the opening, at each SNAPSHOT_FRACTIONS of the mass discharged and
    at the end; and the profile of v_z across x at the PROFILE_Z heights, averaged over
    PROFILE_FRAMES record frames from the first fraction (mass flow: flat; funnel: peaked)."""

    def __init__(self, spec):
        self.geometry, self.frames, self.todo = spec.geometry, [], list(params.SNAPSHOT_FRACTIONS)
        w = spec.geometry.section_w_m
        self.x_edges = np.linspace(-0.5 * w, 0.5 * w, params.PROFILE_BINS + 1)
        self.z = np.array(params.PROFILE_Z) * spec.geometry.scale
        self.vz_sum = np.zeros((len(self.z), params.PROFILE_BINS))
        self.count = np.zeros_like(self.vz_sum)
        self.profile_t, self.profile_left = [], 0

    def frame(self, name, t, fraction, pos, rad, vel):
        sel = (np.abs(pos[:, 1]) < params.SNAPSHOT_SLICE) & (pos[:, 2] > -params.DELETE_BELOW)
        cols = np.column_stack([pos[sel], rad[sel], np.linalg.norm(vel[sel], axis=1), vel[sel, 2]])
        self.frames.append((name, t, fraction, cols.astype(np.float32).reshape(-1, 6)))

    def __call__(self, t, fraction, pos, rad, vel):
        """One record frame (t from the opening, s; fraction of the mass discharged)."""
        if not self.frames:
            self.frame("opened", t, fraction, pos, rad, vel)
        while self.todo and fraction >= self.todo[0]:
            if self.todo[0] == params.SNAPSHOT_FRACTIONS[0]:
                self.profile_left = params.PROFILE_FRAMES
            self.frame(f"{100 * self.todo.pop(0):g} % discharged", t, fraction, pos, rad, vel)
        if self.profile_left > 0:
            self.profile_left -= 1
            self.profile_t.append(t)
            b = np.digitize(pos[:, 0], self.x_edges) - 1
            ok = (b >= 0) & (b < params.PROFILE_BINS)
            for k, z in enumerate(self.z):
                sel = ok & (np.abs(pos[:, 2] - z) < params.PROFILE_BAND)
                np.add.at(self.vz_sum[k], b[sel], vel[sel, 2])
                np.add.at(self.count[k], b[sel], 1)

    def arrays(self):
        """The contents of snapshots.npz (units: m, m/s, s)."""
        g = self.geometry
        out = {"frame_names": np.array([f[0] for f in self.frames]),
               "frame_t_s": np.array([f[1] for f in self.frames]),
               "frame_fraction": np.array([f[2] for f in self.frames]),
               "columns": np.array(["x_m", "y_m", "z_m", "r_m", "speed_m_s", "vz_m_s"]),
               "slice_half_m": np.array(params.SNAPSHOT_SLICE),
               "hopper": np.array(g.hopper),
               "geometry_m": np.array([g.outlet_m, g.section_w_m, g.h_hopper_m, g.h_total_m]),
               "profile_z_m": self.z, "profile_x_edges_m": self.x_edges,
               "profile_t_s": np.array(self.profile_t),
               "profile_vz_m_s": np.divide(self.vz_sum, self.count, out=np.full_like(self.vz_sum, np.nan),
                                           where=self.count > 0),
               "profile_count": self.count.astype(np.int32)}
        for k, f in enumerate(self.frames):
            out[f"frame{k}"] = f[3]
        return out


class LeavingClock:
    """When the last sphere left the silo (simulated s), for the stop rule and the T_d of a residue.

    A sphere has left when the count of sphere centres above the outlet plane falls to a new low: one that
    crosses z = 0 and hangs there on a bridge to the rim or to other spheres has left the silo, and one
    that flickers back and forth across z = 0 counts once. Its erasure DELETE_BELOW under the outlet
    (t_erased_s) comes later, or never for a sphere held under the outlet."""

    def __init__(self, n_in):
        self.n_low, self.t_crossed_s, self.t_erased_s = n_in, 0.0, 0.0

    def update(self, t, n_in, erased):
        """t: simulated time (s); n_in: sphere centres above z = 0; erased: spheres erased at this frame."""
        if n_in < self.n_low:
            self.n_low, self.t_crossed_s = n_in, t
        if erased:
            self.t_erased_s = t

    @property
    def t_last_s(self):
        return max(self.t_crossed_s, self.t_erased_s)
