"""The full wagon's exact equations of motion derived anew with sympy.physics.mechanics (issue 10, item 2).

The reference engine's exact kinematics (reference_ode/full_kernels.py) were derived by hand: a configuration-
dependent roll inertia ``J_roll cos^2(theta) + J_yaw sin^2(theta)``, its velocity terms, and the exact vertical
displacement of every attachment point. Here sympy derives them from the rigid bodies alone: each body a
``RigidBody`` with the inertia dyadic ``diag(J_roll, J_pitch, J_yaw)`` in its own frame, turned by roll about the
longitudinal axis and then pitch about the rolled lateral axis (docs/model.md §2.5), its centre moving vertically;
a point ``(s, y)`` of a body at ``s B.x + y B.y`` from its centre; springs and dampers along the vertical between
two points, Hertz contacts at the wheels, gravity. Lagrange's equations (``LagrangesMethod``, the dampers through
Rayleigh's function) give ``M(q) q'' = f(q, q')``, which must reproduce the reference's accelerations to round-off
at states far from equilibrium (angles of 10-20 mrad, rates of 0.05 rad/s), where every term counts.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sm  # a dev dependency (pyproject.toml)
import sympy.physics.mechanics as me

import reference_ode
from wagon.layout import Point
from wagon.parameters import load_preset

SPEED = 100 / 3.6  # m/s; the track is flat here, so the speed enters nothing


def _lagrange_accelerations(model):
    """``q'' (q, q')`` of ``model``'s layout by sympy, as a numeric function of the state (shape (2 n,))."""
    lay, params = model.layout, model.params
    n = model.n_dof
    q = me.dynamicsymbols(f"q0:{n}")
    qd = [x.diff(me.dynamicsymbols._t) for x in q]
    g = params.environment.gravity_m_per_s2
    G = params.hertz_coefficient
    N = me.ReferenceFrame("N")  # x along the track (s), y lateral (the layout's y), z down
    ground = me.Point("ground")
    ground.set_vel(N, 0)

    def coordinate(body: str, c: str):
        i = lay.dof_index(body, c)
        return q[i] if i >= 0 else sm.Integer(0)

    frames, centres, energy, potential = {}, {}, sm.Integer(0), sm.Integer(0)
    for b in lay.bodies:
        z, theta, phi = (coordinate(b.name, c) for c in ("z", "pitch", "roll"))
        # roll about N.x, then pitch about the rolled lateral axis; our pitch is nose-up positive, a rotation
        # about +y of -theta (a point at +s then moves down by s sin(theta) when level)
        frame = N.orientnew(f"{b.name}_frame", "Body", (phi, -theta, 0), "XYZ")
        centre = ground.locatenew(f"{b.name}_centre", z * N.z)
        centre.set_vel(N, centre.pos_from(ground).dt(N))
        inertia = me.inertia(frame, b.roll_inertia_kg_m2, b.pitch_inertia_kg_m2, b.yaw_inertia_kg_m2)
        body = me.RigidBody(b.name, centre, frame, b.mass_kg, (inertia, centre))
        energy += body.kinetic_energy(N)
        potential += -b.mass_kg * g * z
        frames[b.name], centres[b.name] = frame, centre

    def down(point: Point):
        """The point's downward displacement from the unloaded reference [m]."""
        if point.is_ground:
            return sm.Integer(0)
        frame = frames[point.body]
        return (centres[point.body].pos_from(ground) + point.s_m * frame.x + point.y_m * frame.y).dot(N.z)

    rayleigh = sm.Integer(0)
    for s in lay.suspensions:
        stretch = down(s.upper) - down(s.lower)
        potential += sm.Rational(1, 2) * s.stiffness_n_per_m * stretch**2
        rayleigh += sm.Rational(1, 2) * s.damping_n_s_per_m * stretch.diff(me.dynamicsymbols._t) ** 2
    for c in lay.contacts:  # every wheel compressed at the states tested (checked there): F = h (d / G)^1.5
        potential += c.hertz_scale * sm.Rational(2, 5) * down(c.point) ** sm.Rational(5, 2) / G ** sm.Rational(3, 2)
    lagrange = me.LagrangesMethod(energy - potential, q)
    lagrange.form_lagranges_equations()
    forcing = lagrange.forcing - sm.Matrix([rayleigh.diff(v) for v in qd])
    qs, vs = sm.symbols(f"x0:{n}"), sm.symbols(f"v0:{n}")
    plain = dict(zip(qd, vs, strict=True)) | dict(zip(q, qs, strict=True))
    mass = sm.lambdify((qs, vs), lagrange.mass_matrix.subs(plain), "numpy")
    force = sm.lambdify((qs, vs), forcing.subs(plain), "numpy")

    def accelerations(y: np.ndarray) -> np.ndarray:
        x, v = y[:n], y[n:]
        return np.linalg.solve(np.asarray(mass(x, v), dtype=float), np.asarray(force(x, v), dtype=float).ravel())

    return accelerations


@pytest.mark.integration
def test_reference_exact_full_accelerations_are_lagranges_equations_of_the_rigid_bodies():
    params = load_preset("paper").replace({"track.irregularity_depth_m": 0.0})
    model = reference_ode.build_model(params, "full", kinematics="exact")
    small_angle = reference_ode.build_model(params, "full", kinematics="paper")
    accelerations = _lagrange_accelerations(model)
    n = model.n_dof
    rng = np.random.default_rng(3)
    y_static = model.static_equilibrium().state()
    for _ in range(3):
        y = y_static.copy()
        for i, name in enumerate(model.layout.dof_names):
            if name.endswith(("pitch", "roll")):
                size = 0.02 if name.startswith("carbody") else 2e-3 if name.startswith("bogie") else 3e-4
                y[i] += rng.uniform(-size, size)  # a wheelset rolls by less than its wheels' 0.7 mm compression
                y[n + i] += rng.uniform(-0.05, 0.05)
            else:
                y[i] += rng.uniform(-2e-5, 2e-5)
                y[n + i] += rng.uniform(-0.01, 0.01)
        assert np.all(model.contact_forces(0.0, y, SPEED) > 0.0)  # the Hertz law's compressed branch
        theirs = accelerations(y)
        # each coordinate to round-off of its own acceleration (measured 1.8e-15 of the largest), so that the car
        # body's roll, where the yaw inertia enters, is checked on its own scale
        np.testing.assert_allclose(model.rhs(0.0, y, SPEED)[n:], theirs, rtol=1e-9, atol=1e-14 * np.abs(theirs).max())
        # the small-angle model is not these equations: the check tells them apart (measured 2.3e-5 of the largest)
        assert not np.allclose(small_angle.rhs(0.0, y, SPEED)[n:], theirs, rtol=1e-6)
