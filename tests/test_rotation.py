"""Conventions of Section III-A against hand computations and each other."""

import math

import numpy as np
from numpy.testing import assert_allclose

from vtolftc.model import rotation as rot

COMPILED_LOOP = False  # small kernels of their own only: run while another worker compiles the loop (conftest)


def test_rotation_is_orthonormal_with_unit_determinant(rng):
    for _ in range(50):
        g = rng.uniform([-math.pi, -1.5, -math.pi], [math.pi, 1.5, math.pi])
        r = rot.rotation_of(g)
        assert_allclose(r.T @ r, np.eye(3), atol=1e-14)
        assert math.isclose(np.linalg.det(r), 1.0, abs_tol=1e-14)


def test_rotation_matches_zyx_composition():
    phi, theta, psi = 0.3, -0.4, 1.1
    rx = np.array([[1, 0, 0], [0, math.cos(phi), -math.sin(phi)], [0, math.sin(phi), math.cos(phi)]])
    ry = np.array([[math.cos(theta), 0, math.sin(theta)], [0, 1, 0], [-math.sin(theta), 0, math.cos(theta)]])
    rz = np.array([[math.cos(psi), -math.sin(psi), 0], [math.sin(psi), math.cos(psi), 0], [0, 0, 1]])
    assert_allclose(rot.rotation_of([phi, theta, psi]), rz @ ry @ rx, atol=1e-15)


def test_quaternion_and_euler_round_trip(rng):
    for _ in range(50):
        g = rng.uniform([-3.0, -1.5, -3.0], [3.0, 1.5, 3.0])
        q = rot.quat_of(g)
        assert math.isclose(np.linalg.norm(q), 1.0, abs_tol=1e-15)
        assert_allclose(rot.quat_rotation_of(q), rot.rotation_of(g), atol=1e-14)
        assert_allclose(rot.euler_of(rot.rotation_of(g)), g, atol=1e-12)


def _rate(f, g, gd, h=1e-6):
    """d/dt f(gamma(t)) along gamma_dot = gd, by central differences."""
    return (f(g + h * gd) - f(g - h * gd)) / (2 * h)


def test_theta_maps_euler_rates_to_body_rates(rng):
    """(6): Theta(gamma) gamma_dot = omega, where omega^x = R^T R_dot."""
    for _ in range(20):
        g = rng.uniform(-1.2, 1.2, 3)
        gd = rng.uniform(-2, 2, 3)
        w_hat = rot.rotation_of(g).T @ _rate(rot.rotation_of, g, gd)
        omega = np.array([w_hat[2, 1], w_hat[0, 2], w_hat[1, 0]])
        assert_allclose(rot.theta_of(g) @ gd, omega, atol=1e-8)


def test_theta_dot_is_the_time_derivative(rng):
    for _ in range(20):
        g = rng.uniform(-1.2, 1.2, 3)
        gd = rng.uniform(-2, 2, 3)
        assert_allclose(rot.theta_dot_of(g, gd), _rate(rot.theta_of, g, gd), atol=1e-8)


def test_theta_inverse_closed_form(rng):
    for _ in range(20):
        g = rng.uniform(-1.5, 1.5, 3)
        assert_allclose(rot.theta_inverse_of(g) @ rot.theta_of(g), np.eye(3), atol=1e-12)
        assert math.isclose(np.linalg.det(rot.theta_of(g)), math.cos(g[1]), abs_tol=1e-14)


def test_kernels_index_records_by_name_only():
    """No raw integer index into a record array (state, vehicle, controller parameters and state,
    simulation settings, reference, statistics, log row, controller output, rotor faults, loop state)
    in the package's source: every index is a name of vtolftc.layout, so a record can change shape."""
    import re
    from pathlib import Path

    import vtolftc

    records = r"(x|xs|veh|cp|cs|sim|ref|refout|stats|row|cout|rf|lp)"
    raw = re.compile(rf"\b{records}\[\s*\d+\s*[]:,]")
    hits = []
    for path in Path(vtolftc.__file__).parent.rglob("*.py"):
        for n, line in enumerate(path.read_text().splitlines(), 1):
            code = line.split("#", 1)[0]
            if raw.search(code) and "``" not in line:
                hits.append(f"{path.name}:{n}: {line.strip()}")
    assert hits == []


def test_wrap_angle_is_pythons_modulo_to_the_bit(rng):
    """The compiled wrap skips the modulo for angles in range: the same bits as (a + pi) % 2 pi - pi
    everywhere, in range, at its edges and far outside it."""
    edges = [0.0, -0.0, math.pi, -math.pi, math.nextafter(math.pi, 0.0), math.nextafter(-math.pi, -4.0),
             2 * math.pi, -2 * math.pi, 3 * math.pi, 1e-300, -1e-300, 5e-324, 1e17, -1e17, math.inf, -math.inf, math.nan]
    for a in [*edges, *rng.uniform(-4.0, 4.0, 400), *rng.uniform(-1e4, 1e4, 100)]:
        a = float(a)
        want = (a + math.pi) % (2.0 * math.pi) - math.pi
        got = rot.wrap_angle(a)
        assert np.float64(got).tobytes() == np.float64(want).tobytes(), (a, got, want)
        assert math.isnan(got) or -math.pi <= got <= math.pi, (a, got)  # pi: rounding, for a just below -pi
