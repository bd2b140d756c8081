"""Liquid bridges between the spheres and the silo walls (sphere-plane), and the vibration.

The paper (Sect. 2) puts liquid bridges "between contacting pairs of particles and between
contacting particles with the silo wall". Neither of YADE's bridge laws gives the second:
Scholtès' Law2_ScGeom_CapillaryPhys_Capillarity makes menisci between spheres only, and
ViscElCap's facet bridge uses the equal-sphere form with R = the sphere radius, half the
sphere-plane force. So the wall bridge is this module's engine (a PyRunner inside the
engine loop, between the contact laws and the NewtonIntegrator), the same for every law,
so that "wet walls" is one factor of the bridge-model study, independent of the law.

Wall bridge (SI units): a constant-volume pendular bridge of volume Vb (the calibration's
sphere-sphere volume at contact, 1e-9 m^3) and surface tension gamma_eff = c* K gamma
(the c* scaling of Sect. 4, K the calibration's force factor) between a sphere of radius R
and a plane at surface gap H >= 0, contact angle theta. Its force is Willett et al.'s (2000)
fit to Laplace-Young bridges between two spheres with the harmonic radius
r_eff = 2 R1 R2 / (R1 + R2), in its sphere-plane limit r_eff = 2R (the Derjaguin equivalence:
near the axis a sphere at a plane has the gap profile of two spheres of radius 2R):

    F(H) = 2 pi (2R) gamma F*(H, V*),  V* = Vb / (2R)^3,   F(0) ~ 0.9 x 4 pi R gamma at 1e-9 m^3

twice the equal-sphere bridge at the same gap (tests compare it with a Laplace-Young solution).
While the sphere overlaps the wall the contact value F(0) acts (as Scholtès' law does between
spheres). A bridge forms when the sphere touches the wall and breaks at Willett's eq. (15)
(Lian et al. 1993) rupture gap for the same pair:

    S_c = (1 + theta/2) (V*^(1/3) + 0.1 V*^(2/3)) 2R                         (about 1.0 mm)

It then stays broken until the sphere touches the wall again.

Called every K steps (K > 1, --wall-bridge-every): each sphere's bridge force is set as a YADE
permanent force (O.forces.setPermF) and held for the K steps until the next call; formation and
rupture are then seen up to K - 1 steps late. At overlap the held force is exact (F(0) on a fixed
wall normal). K = 1 adds the forces every step (O.forces.addF), as before.

Geometry: every side wall of the Fig. 1 silo is, in the plane of its normal and z, a polyline
(hopper segment, vertical segment). A sphere bridges to a segment only where its centre
projects inside the segment (no bridges to the outlet edge or the hopper-section corner line).
"""
import math

import numpy as np

RUPTURE_REFRESH = 25   # steps between refreshes of the candidate list (spheres near a wall)


# Willett et al. 2000 (Langmuir 16, 9396), appendix: ln F* = f1 - f2 exp(f3 ln S+ + f4 ln^2 S+), the fit to
# Laplace-Young solutions of a constant-volume bridge; coefficients are polynomials in ln V* (rows) and in
# theta, theta^2 (columns: constant, theta, theta^2), theta in rad.
_WILLETT = {
    "f1": ((-0.44507, 0.050832, -1.1466), (-0.1119, -0.000411, -0.1490),
           (-0.012101, -0.0036456, -0.01255), (-0.0005, -0.0003505, -0.00029076)),
    "f2": ((1.9222, -0.57473, -1.2918), (-0.0668, -0.1201, -0.22574), (-0.0013375, -0.0068988, -0.01137)),
    "f3": ((1.268, -0.01396, -0.23566), (0.198, 0.092, -0.06418), (0.02232, 0.02238, -0.009853),
           (0.0008585, 0.001318, -0.00053)),
    "f4": ((-0.010703, 0.073776, -0.34742), (0.03345, 0.04543, -0.09056), (0.0018574, 0.004456, -0.006257)),
}


def _willett_coefficient(name, ln_v, theta):
    return sum((c0 + c1 * theta + c2 * theta * theta) * ln_v ** k for k, (c0, c1, c2) in enumerate(_WILLETT[name]))


def willett_force(s, r_eff, vb, gamma, theta=0.0):
    """Willett 2000 bridge force (N) between two spheres of harmonic radius r_eff = 2 R1 R2 / (R1 + R2)
    (m) at surface separation s (m; <= 0: the contact value), bridge volume vb (m^3), gamma (N/m):
    F = 2 pi r_eff gamma F*(S+, V*), S+ = (s/2) sqrt(r_eff / vb), V* = vb / r_eff^3."""
    r_eff = np.asarray(r_eff, float)
    ln_v = np.log(vb / r_eff ** 3)
    s_plus = np.maximum(np.asarray(s, float), 0.0) * 0.5 * np.sqrt(r_eff / vb)
    f = {k: _willett_coefficient(k, ln_v, theta) for k in _WILLETT}
    with np.errstate(divide="ignore"):
        ln_s = np.log(s_plus)
        tail = np.where(s_plus > 0, f["f2"] * np.exp(f["f3"] * ln_s + f["f4"] * ln_s * ln_s), 0.0)
    return 2.0 * math.pi * r_eff * gamma * np.exp(f["f1"] - tail)


def sphere_plane_force(h, radius, vb, gamma, theta=0.0):
    """Attractive force (N, >= 0) of the sphere-plane bridge at surface gap h (m; <= 0: the contact
    value): Willett's bridge with r_eff = 2 radius, the sphere-plane limit R2 -> inf of the harmonic
    radius. radius (m), vb (m^3), gamma (N/m), theta (rad). Rupture is not applied here."""
    return willett_force(h, 2.0 * np.asarray(radius, float), vb, gamma, theta)


def rupture_gap(radius, vb, theta=0.0):
    """Rupture gap S_c (m) of the sphere-plane bridge, Willett 2000 eq. (15) with R_eff = 2R."""
    r_eff = 2.0 * np.asarray(radius, float)
    v_star = vb / r_eff ** 3
    return (1.0 + 0.5 * theta) * (v_star ** (1 / 3) + 0.1 * v_star ** (2 / 3)) * r_eff


def wall_polylines(hopper, outlet, section, h_hopper, h_top):
    """Side walls as {side: [(p0, p1), ...]} in (a, z), a the coordinate along the side's outward
    axis (side "+x": a = x, "-x": a = -x, ...), lengths in m."""
    slope = ((0.5 * outlet, 0.0), (0.5 * section, h_hopper))
    vertical = ((0.5 * section, h_hopper), (0.5 * section, h_top))
    straight = ((0.5 * section, 0.0), (0.5 * section, h_top))
    inclined = [slope, vertical]
    return {"+x": inclined, "-x": inclined,
            "+y": inclined if hopper == "pyramid" else [straight],
            "-y": inclined if hopper == "pyramid" else [straight]}


_AXES = {"+x": (0, 1.0), "-x": (0, -1.0), "+y": (1, 1.0), "-y": (1, -1.0)}


def wall_gaps(pos, radius, polylines):
    """Surface gaps (n, k) of n spheres to the k wall segments (np.inf where the centre does
    not project inside a segment), and the outward unit normals (k, 3) of the segments."""
    pos = np.asarray(pos, float).reshape(-1, 3)
    gaps, normals = [], []
    for side, segments in polylines.items():
        axis, sign = _AXES[side]
        a, z = sign * pos[:, axis], pos[:, 2]
        for (a0, z0), (a1, z1) in segments:
            ea, ez = a1 - a0, z1 - z0
            length = math.hypot(ea, ez)
            ea, ez = ea / length, ez / length
            t = (a - a0) * ea + (z - z0) * ez                # position along the segment
            dist = -(a - a0) * ez + (z - z0) * ea            # centre to the wall, > 0 inside
            gaps.append(np.where((t >= 0) & (t <= length), dist - radius, np.inf))
            n_out = np.zeros(3)
            n_out[axis], n_out[2] = sign * ez, -ea            # outward: +a rotated by the wall's tilt
            normals.append(n_out)
    return np.stack(gaps, axis=1), np.array(normals)


class WallGeometry:
    """wall_gaps for many calls on the same polylines: the segments' constants once, then every segment
    at once (arrays (n, k)); the same operations on the same doubles as wall_gaps, so the same gaps."""

    def __init__(self, polylines):
        axes, signs, a0s, z0s, eas, ezs, lengths, normals = [], [], [], [], [], [], [], []
        for side, segments in polylines.items():
            axis, sign = _AXES[side]
            for (a0, z0), (a1, z1) in segments:
                ea, ez = a1 - a0, z1 - z0
                length = math.hypot(ea, ez)
                ea, ez = ea / length, ez / length
                n_out = np.zeros(3)
                n_out[axis], n_out[2] = sign * ez, -ea
                axes.append(axis), signs.append(sign), a0s.append(a0), z0s.append(z0)
                eas.append(ea), ezs.append(ez), lengths.append(length), normals.append(n_out)
        self.axes, self.signs = np.array(axes), np.array(signs, float)
        self.a0, self.z0, self.ea, self.ez = (np.array(v, float) for v in (a0s, z0s, eas, ezs))
        self.length, self.normals = np.array(lengths, float), np.array(normals)

    def gaps(self, pos, radius):
        """(gaps (n, k), normals (k, 3)) as wall_gaps(pos, radius, polylines)."""
        pos = np.asarray(pos, float).reshape(-1, 3)
        a = self.signs * pos[:, self.axes]
        z = pos[:, 2:3]
        da, dz = a - self.a0, z - self.z0
        t = da * self.ea + dz * self.ez
        dist = -da * self.ez + dz * self.ea
        inside = (t >= 0) & (t <= self.length)
        return np.where(inside, dist - np.asarray(radius, float)[:, None], np.inf), self.normals


class SpherePlaneForce:
    """sphere_plane_force(h, radius[i], vb, gamma, theta) for spheres i of fixed radii: what depends on the
    radius alone (Willett's coefficients, the scales) is computed once, in the same operations, so each
    call gives the same doubles as sphere_plane_force."""

    def __init__(self, radius, vb, gamma, theta=0.0):
        r_eff = 2.0 * np.asarray(radius, float)
        ln_v = np.log(vb / r_eff ** 3)
        self.scale = np.sqrt(r_eff / vb)
        self.f = {k: np.asarray(_willett_coefficient(k, ln_v, theta)) for k in _WILLETT}
        self.pre = 2.0 * math.pi * r_eff * gamma

    def __call__(self, h, idx):
        """Force (N) on the spheres idx at gaps h (arrays of the same length)."""
        f1, f2, f3, f4 = (self.f[k][idx] for k in ("f1", "f2", "f3", "f4"))
        s_plus = np.maximum(np.asarray(h, float), 0.0) * 0.5 * self.scale[idx]
        with np.errstate(divide="ignore"):
            ln_s = np.log(s_plus)
            tail = np.where(s_plus > 0, f2 * np.exp(f3 * ln_s + f4 * ln_s * ln_s), 0.0)
        return self.pre[idx] * np.exp(f1 - tail)


def calls_between_refreshes(refresh, every):
    """Calls of the engine between two refreshes of its candidate list: about `refresh` steps apart
    whatever the steps K = every between calls (refresh at K = 1, max(1, refresh // K) above)."""
    if isinstance(every, bool) or int(every) != every or every < 1:
        raise ValueError(f"every must be an integer >= 1 (steps), got {every!r}")
    return refresh if every == 1 else max(1, refresh // int(every))


class WallBridges:
    """Sphere-wall bridges in a running YADE scene: call() from a PyRunner every `every` steps (K).

    sphere_ids: the spheres; gamma (N/m) the effective surface tension c* K gamma; vb (m^3);
    theta (rad). Bridges exist from the first call on every sphere touching a wall. every = 1: the
    forces are added for this step (addF); every = K > 1: they are set as permanent forces and held
    until the next call, and the candidate list is refreshed every max(1, refresh // K) calls (about
    every `refresh` steps, as at K = 1)."""

    def __init__(self, sphere_ids, polylines, gamma, vb, theta=0.0, refresh=RUPTURE_REFRESH, every=1):
        refresh = calls_between_refreshes(refresh, every)
        from yade import O
        self.every = int(every)
        self.polylines, self.gamma, self.vb, self.theta, self.refresh = polylines, gamma, vb, theta, refresh
        self.ids = [i for i in sphere_ids if O.bodies[i] is not None]
        self.radius = np.array([O.bodies[i].shape.radius for i in self.ids])
        self.s_c = rupture_gap(self.radius, vb, theta)
        self.bridged = np.zeros((len(self.ids), sum(len(s) for s in polylines.values())), bool)
        self.calls, self.formed, self.ruptured = 0, 0, 0
        self.cand = None
        self.walls = WallGeometry(polylines)
        self._force_of = None
        self.held = np.zeros((len(self.ids), 3)) if self.every > 1 else None   # permanent force per sphere, N

    def _positions(self, idx):
        """Centres (n, 3) of the spheres self.ids[idx]; a deleted sphere is put far below the silo
        (no segment there: its bridges break). A Vector3 is read by index, p[0], p[1], p[2]: the same
        doubles as tuple(p), 6x faster (measured: 1.1 against 7.2 ms for 1,400 spheres); the container
        is looked up once, not per sphere."""
        from yade import O
        bodies, ids, out = O.bodies, self.ids, []
        append = out.append
        for j in idx:
            b = bodies[ids[j]]
            if b is None:
                append((0.0, 0.0, -1e3))
            else:
                p = b.state.pos
                append((p[0], p[1], p[2]))
        return np.array(out, float).reshape(-1, 3)

    def _refresh(self):
        """Drop deleted spheres; candidates are those within S_c + 5 mm of a wall or bridged."""
        from yade import O
        bodies = O.bodies
        alive = np.array([bodies[i] is not None for i in self.ids], bool)
        if not alive.all() or self._force_of is None:
            if self.held is not None:
                self._release(np.flatnonzero(~alive))
                self.held = self.held[alive]
            self.ids = [i for i, a in zip(self.ids, alive) if a]
            self.radius, self.s_c, self.bridged = self.radius[alive], self.s_c[alive], self.bridged[alive]
            self._force_of = SpherePlaneForce(self.radius, self.vb, self.gamma, self.theta)
        gaps, _ = self.walls.gaps(self._positions(range(len(self.ids))), self.radius)
        near = (gaps.min(axis=1) < self.s_c + 5e-3) | self.bridged.any(axis=1)
        self.cand = np.flatnonzero(near)

    def _release(self, idx):
        """Zero the permanent force of the spheres self.ids[idx] that hold one (bridge broken, sphere erased)."""
        from yade import O
        idx = np.asarray(idx, int)
        idx = idx[np.any(self.held[idx] != 0.0, axis=1)]
        for j in idx.tolist():
            O.forces.setPermF(self.ids[j], (0.0, 0.0, 0.0))
        self.held[idx] = 0.0

    def _hold(self, c, rows, cols, f, normals):
        """every > 1: set each candidate's summed bridge force (N) as its permanent force where it changed
        (a broken or erased one's to zero); it then acts until the next call."""
        from yade import O
        force = np.zeros((len(c), 3))
        np.add.at(force, rows, f[:, None] * normals[cols])
        changed = np.flatnonzero(np.any(force != self.held[c], axis=1))
        ids, sph = self.ids, c[changed]
        setp = O.forces.setPermF
        for j, fv in zip(sph.tolist(), force[changed].tolist()):
            setp(ids[j], fv)
        self.held[sph] = force[changed]

    def __call__(self):
        from yade import O
        if self.cand is None or self.calls % self.refresh == 0:
            self._refresh()
        self.calls += 1
        c = self.cand
        if not len(c):
            return
        gaps, normals = self.walls.gaps(self._positions(c), self.radius[c])
        was = self.bridged[c]
        now = (was | (gaps <= 0.0)) & (gaps < self.s_c[c, None])
        self.formed += int(np.sum(now & ~was))
        self.ruptured += int(np.sum(was & ~now))
        self.bridged[c] = now
        rows, cols = np.nonzero(now)
        if self.held is not None:
            self._hold(c, rows, cols, self._force_of(gaps[rows, cols], c[rows]) if len(rows) else np.zeros(0), normals)
            return
        if not len(rows):
            return
        sph = c[rows]
        f = self._force_of(gaps[rows, cols], sph)
        # every sphere in rows was alive in _positions above (a deleted one has no gap), so each gets
        # its force; one array product and plain lists for addF (a numpy row per call cost 7x more)
        forces = (f[:, None] * normals[cols]).tolist()
        ids = self.ids
        add = O.forces.addF
        for j, fv in zip(sph.tolist(), forces):
            add(ids[j], fv)

    def count(self):
        """Bridges standing now."""
        return int(self.bridged.sum())


class GravityModulation:
    """Vertical vibration of the silo in its own frame: g_z(t) = -g (1 + Gamma sin(2 pi f t)),
    t from the opening; Gamma = A omega^2 / g (A amplitude, omega = 2 pi f). Call every step."""

    def __init__(self, newton, g, gamma_vib, freq, t0):
        self.newton, self.g, self.gamma_vib, self.omega, self.t0 = newton, g, gamma_vib, 2 * math.pi * freq, t0

    def __call__(self):
        from yade import O
        t = O.time - self.t0
        self.newton.gravity = (0.0, 0.0, -self.g * (1.0 + self.gamma_vib * math.sin(self.omega * t)))

    def amplitude_m(self):
        """Displacement amplitude A = Gamma g / omega^2 (m)."""
        return self.gamma_vib * self.g / self.omega ** 2
