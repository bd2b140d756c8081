"""The wall-bridge engine's per-step arrays (wall_bridges.WallGeometry, SpherePlaneForce) give the same
doubles as the reference functions wall_gaps and sphere_plane_force: the engine's speed-up changes no bit."""
import numpy as np
import pytest

import wall_bridges as wb


@pytest.mark.parametrize("hopper", ["pyramid", "wedge"])
def test_wall_geometry_gives_the_gaps_of_wall_gaps_bit_for_bit(hopper):
    lines = wb.wall_polylines(hopper, 0.0425, 0.073, 0.1, 0.8)
    walls = wb.WallGeometry(lines)
    rng = np.random.default_rng(5)
    for n in (1, 7, 300, 1401):
        pos = np.column_stack([rng.uniform(-0.04, 0.04, n), rng.uniform(-0.04, 0.04, n), rng.uniform(-0.1, 0.5, n)])
        rad = rng.uniform(0.0028, 0.0045, n)
        want, normals = wb.wall_gaps(pos, rad, lines)
        got, got_normals = walls.gaps(pos, rad)
        assert np.array_equal(got, want) and np.array_equal(got_normals, normals)


def test_a_plate_segment_too():
    plate = {"+x": [((-0.03, 0.0), (0.03, 0.0))]}
    pos = np.array([[0.0, 0.01, 3.55e-3 + 2e-4], [0.02, -0.01, 3.55e-3], [0.05, 0.0, 3.55e-3]])
    rad = np.full(3, 3.55e-3)
    assert np.array_equal(wb.WallGeometry(plate).gaps(pos, rad)[0], wb.wall_gaps(pos, rad, plate)[0])


@pytest.mark.parametrize("theta", [0.0, 0.3])
def test_sphere_plane_force_per_sphere_gives_the_same_doubles(theta):
    rng = np.random.default_rng(11)
    rad = rng.uniform(0.0028, 0.0045, 2000)
    force = wb.SpherePlaneForce(rad, 1e-9, 0.4567, theta)
    for m in (1, 5, 250, 2000):
        idx = np.sort(rng.choice(len(rad), m))
        h = np.where(rng.random(m) < 0.2, 0.0, rng.uniform(-1e-4, 1.2e-3, m))    # contact, gaps, overlaps
        assert np.array_equal(force(h, idx), wb.sphere_plane_force(h, rad[idx], 1e-9, 0.4567, theta))
