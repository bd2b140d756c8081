"""The silo of Fig. 1 at scale S: cross-section, facet strips, lock, and the lattice of the fill cloud (m)."""
import math

import numpy as np

import params


def lattice_geometry(r_max, scale=1.0):
    """(spacing a, half width w, lowest layer z0) of the fill lattice, m, for the largest radius
    r_max: the one definition lattice_positions builds and max_particles counts."""
    return (2.0 * r_max * 1.06, 0.5 * scale * params.SECTION_W - r_max * 1.03,
            scale * params.H_HOPPER + r_max * 1.05)


def max_particles(scale=1.0):
    """Most spheres the fill lattice holds below H_FILL_TOP (at the largest radius of the PSD),
    in the silo scaled by `scale`."""
    r_max = 0.5 * params.d_range()[1]
    a, w, z0 = lattice_geometry(r_max, scale)
    per_row = int(math.floor(2 * w / a + 1e-9)) + 1
    layers = int(math.floor((scale * params.H_FILL_TOP - r_max - z0) / a + 1e-9)) + 1
    return per_row ** 2 * layers


def half_widths(z, hopper, outlet, scale=1.0):
    """(wx, wy): half widths (m) of the silo cross-section at height z above the outlet
    (outlet: the unscaled width; every Fig. 1 length times scale)."""
    s = min(max(z / (scale * params.H_HOPPER), 0.0), 1.0)
    w_in = 0.5 * scale * (outlet + (params.SECTION_W - outlet) * s)
    w_sec = 0.5 * scale * params.SECTION_W
    return (w_in, w_in) if hopper == "pyramid" else (w_in, w_sec)


def wall_levels(scale=1.0):
    """z of the facet strip edges: WALL_BIN_DZ strips up to H_TOTAL, one strip above (heights
    times scale, strips still WALL_BIN_DZ)."""
    n = int(round(scale * params.H_TOTAL / params.WALL_BIN_DZ))
    z = [i * params.WALL_BIN_DZ for i in range(n)] + [scale * params.H_TOTAL, scale * params.H_FILL_TOP]
    return sorted(set(round(v, 9) for v in z + [scale * params.H_HOPPER]))


def build_walls(hopper, outlet, wall_mat, scale=1.0):
    """Facets of the four walls (strips), and the lock, of the silo scaled by `scale`;
    returns (wall_info, lock_ids).

    wall_info: list of (facet id, z_bottom, z_top, inward unit normal, area).
    """
    from yade import O, utils
    levels = wall_levels(scale)
    info = []
    for z0, z1 in zip(levels[:-1], levels[1:]):
        (ax0, ay0), (ax1, ay1) = half_widths(z0, hopper, outlet, scale), half_widths(z1, hopper, outlet, scale)
        for sx, sy in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            if sx:
                quad = [(sx * ax0, -ay0, z0), (sx * ax0, ay0, z0), (sx * ax1, ay1, z1), (sx * ax1, -ay1, z1)]
            else:
                quad = [(-ax0, sy * ay0, z0), (ax0, sy * ay0, z0), (ax1, sy * ay1, z1), (-ax1, sy * ay1, z1)]
            for tri in ((quad[0], quad[1], quad[2]), (quad[0], quad[2], quad[3])):
                v = np.array(tri)
                n = np.cross(v[1] - v[0], v[2] - v[0])
                area = 0.5 * np.linalg.norm(n)
                n /= 2 * area
                centre = v.mean(axis=0)
                if np.dot(n, [-centre[0], -centre[1], 0.0]) < 0:   # point the normal into the silo
                    n = -n
                fid = O.bodies.append(utils.facet(tri, fixed=True, material=wall_mat, wire=True))
                info.append((fid, z0, z1, n, area))
    wx, wy = half_widths(0.0, hopper, outlet, scale)
    lock = [(-wx, -wy, 0), (wx, -wy, 0), (wx, wy, 0), (-wx, wy, 0)]
    lock_ids = [O.bodies.append(utils.facet(t, fixed=True, material=wall_mat))
                for t in ((lock[0], lock[1], lock[2]), (lock[0], lock[2], lock[3]))]
    return info, lock_ids


def lattice_positions(radii, seed, scale=1.0):
    """Non-overlapping jittered lattice of sphere centres above the hopper (the fill cloud)."""
    r_max = float(np.max(radii))
    a, w, z0 = lattice_geometry(r_max, scale)
    xs = np.arange(-w, w + 1e-12, a)
    xs += 0.5 * (-w + w - (xs[0] + xs[-1]))                  # centre the row
    per_layer = len(xs) ** 2
    n_layers = int(math.ceil(len(radii) / per_layer))
    if z0 + (n_layers - 1) * a + r_max > scale * params.H_FILL_TOP:
        raise ValueError(f"--particles {len(radii)} do not fit the fill cloud below {scale * params.H_FILL_TOP} m")
    grid = np.array([(x, y, z0 + k * a) for k in range(n_layers) for x in xs for y in xs])[:len(radii)]
    rng = np.random.default_rng(seed + 7919)
    slack = 0.5 * (a - 2 * radii)[:, None]
    return grid + rng.uniform(-1, 1, size=grid.shape) * slack * np.array([1, 1, 0.5])


def column_floor(x, y, hopper, outlet=params.OUTLET_W, scale=1.0):
    """Height (m) of the hopper wall under the point (x, y): the floor of a surface column."""
    half_in, half_sec = 0.5 * scale * outlet, 0.5 * scale * params.SECTION_W
    off = np.maximum(np.abs(x), np.abs(y)) if hopper == "pyramid" else np.abs(x)
    return np.clip((off - half_in) / (half_sec - half_in), 0.0, 1.0) * (scale * params.H_HOPPER)
