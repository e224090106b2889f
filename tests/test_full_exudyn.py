"""The full 3D wagon on Exudyn (issue 10 items 3 and 5): kinematics, signs, reduction to the half model.

On identical rails nothing excites roll, so the full wagon must reproduce the half wagon: every left/right
pair carries half the planar force and roll stays exactly zero. On unequal rails Exudyn is checked against
the reference's exact kinematics at the planar engine tolerances (the engine's registry entry, EngineTolerances).
"""

import math

import exudyn as exu
import exudyn.itemInterface as eii
import numpy as np
import pytest

import mbs_models.exudyn
import reference_ode
from comparison.dynamics.orbits import first_periodic_section, seed_from_static, shoot_orbit
from comparison.pipeline.registry import engine_spec
from comparison.study.metrics import relative_max_difference
from mbs_models.exudyn.planar import PlanarSystem
from mbs_models.exudyn.solver import ChunkSolver, StepGrid, silent_settings
from mbs_models.exudyn.spatial import SpatialSystem
from wagon.layout import layout
from wagon.model import steps_per_period
from wagon.parameters import load_preset
from wagon.track import wagon_track

PARAMS = load_preset("paper")
SPEED = 100 / 3.6  # m/s, the paper's headline speed

#: Exudyn's engine tolerances (its registry entry).
TOL = engine_spec("exudyn").tolerances


@pytest.fixture(scope="module")
def full():
    return mbs_models.exudyn.build_model(PARAMS, "full")


@pytest.fixture(scope="module")
def half():
    return mbs_models.exudyn.build_model(PARAMS, "half")


def _symmetric(model):
    """Indices of the full state that are the half state (every coordinate but roll, and their rates)."""
    return np.array([i for i, n in enumerate(model.state_names) if "roll" not in n])


def _roll(model):
    return np.array([i for i, n in enumerate(model.state_names) if "roll" in n])


def _system(model, n_copies=1):
    """The full wagon's Exudyn system on flat track (no time dependence), at rest in the unloaded reference."""
    return SpatialSystem(PARAMS, model.layout, model.track, n_copies=n_copies, contact_function="symbolic",
                         speed_m_s=SPEED, flat_track=True)


def _rhs_and_mass(mbs):
    """Exudyn's ODE2 right-hand side (generalized forces) and mass matrix of the current state."""
    solver = exu.MainSolverExplicit()
    settings = silent_settings()
    settings.timeIntegration.solverType = exu.DynamicSolverType.RK44
    solver.InitializeSolver(mbs, settings)
    solver.ComputeODE2RHS(mbs)
    n = int(mbs.systemData.ODE2Size())
    rhs = np.asarray(solver.GetSystemResidual())[:n].copy()
    solver.ComputeMassMatrix(mbs)
    return rhs, np.asarray(solver.GetSystemMassMatrix()).copy()


def _embed(full_model, y_half):
    """A half state as a full state with zero roll."""
    y = np.zeros(2 * full_model.n_dof)
    y[_symmetric(full_model)] = y_half
    return y


# -- kinematics and signs ---------------------------------------------------------------------------------


def test_contact_compression_is_z_plus_y_sin_roll_with_roll_positive_left_down(full):
    """Each wheel's force is ``1/2 ((z + y sin(phi)) / G)^(3/2)``, ``y = +b_0`` left (docs/model.md §2.5)."""
    ps = _system(full)
    y = np.zeros(2 * full.n_dof)
    z, phi = 1.0e-3, 2.0e-4  # a rolled wheelset: the left wheel (y > 0) goes down further
    names = full.state_names
    y[names.index("wheelset1_z")] = z
    y[names.index("wheelset1_roll")] = phi
    ps.set_state(y[None, :])
    forces = ps.contact_forces()[0]
    b0, g = PARAMS.geometry.contact_half_gauge_m, PARAMS.hertz_coefficient
    expected_left = 0.5 * ((z + b0 * math.sin(phi)) / g) ** 1.5
    expected_right = 0.5 * ((z - b0 * math.sin(phi)) / g) ** 1.5
    assert full.layout.contact_names[:2] == ("contact1_left", "contact1_right")
    # 1e-12: the connector's displacement is a difference of positions ~1 m (round-off ~1e-16 m of 1e-3 m)
    assert forces[0] == pytest.approx(expected_left, rel=1e-12)
    assert forces[1] == pytest.approx(expected_right, rel=1e-12)
    assert np.all(forces[2:] == 0.0)


def test_state_round_trips_and_signs_match_the_layout_convention(full):
    ps = _system(full, 2)
    rng = np.random.default_rng(1)
    ys = rng.normal(scale=1e-3, size=(2, 2 * full.n_dof))
    ps.set_state(ys)
    np.testing.assert_array_equal(ps.get_state(), ys)
    signs = dict(zip(full.layout.dof_names, ps.coordinate_signs, strict=True))
    assert signs["carbody_z"] == -1.0 and signs["carbody_pitch"] == -1.0 and signs["carbody_roll"] == 1.0
    assert signs["wheelset3_roll"] == 1.0


def test_pitched_and_rolled_point_moves_down_by_exact_kinematics(full):
    """A suspension's force on the car body follows ``z + s sin(theta) cos(phi) + y sin(phi)`` exactly.

    Only the car body moves; the static solve is not involved: the generalized force of the secondary at
    ``(s, y) = (-l, +b_s)`` is ``-k (dz) * d(dz)/dq``, so the car body's bounce force from Exudyn's own
    right-hand side equals minus the sum of the spring forces at the displaced points.
    """
    ps = _system(full)
    y = np.zeros(2 * full.n_dof)
    names = full.state_names
    z, theta, phi = 2.0e-3, 3.0e-3, -4.0e-3
    y[names.index("carbody_z")], y[names.index("carbody_pitch")], y[names.index("carbody_roll")] = z, theta, phi
    ps.set_state(y[None, :])
    rhs, _ = _rhs_and_mass(ps.mbs)
    idx = ps.dof_index[0]
    f_ours = ps.coordinate_signs * rhs[idx]
    m, grav = PARAMS.carbody.mass_kg, PARAMS.environment.gravity_m_per_s2
    f_z = m * grav
    f_theta = 0.0
    f_phi = 0.0
    for sus in full.layout.suspensions:
        if sus.upper.body != "carbody":
            continue
        s, b = sus.upper.s_m, sus.upper.y_m
        down = z + s * math.sin(theta) * math.cos(phi) + b * math.sin(phi)
        force = sus.stiffness_n_per_m * down  # compression of the spring (bogies at rest)
        f_z -= force
        f_theta -= force * s * math.cos(theta) * math.cos(phi)
        f_phi -= force * (-s * math.sin(theta) * math.sin(phi) + b * math.cos(phi))
    i = full.layout.dof_index
    # 1e-11 relative: sums of ~1e5 N spring forces; the kinematics' own error would be ~1e-3 relative
    assert f_ours[i("carbody", "z")] == pytest.approx(f_z, rel=1e-11)
    assert f_ours[i("carbody", "pitch")] == pytest.approx(f_theta, rel=1e-11)
    assert f_ours[i("carbody", "roll")] == pytest.approx(f_phi, rel=1e-11)


def test_mass_matrix_is_the_constrained_body_with_its_yaw_inertia(full):
    """At pitch ``theta`` the car body's roll inertia is ``J_roll cos^2 + J_yaw sin^2`` (docs/model.md §2.5)."""
    ps = _system(full)
    y = np.zeros(2 * full.n_dof)
    theta = 0.02
    y[full.state_names.index("carbody_pitch")] = theta
    y[full.state_names.index("carbody_roll")] = 0.01
    ps.set_state(y[None, :])
    _, mass = _rhs_and_mass(ps.mbs)
    idx = ps.dof_index[0]
    i = full.layout.dof_index
    body = full.layout.body("carbody")
    block = mass[np.ix_(idx, idx)][np.ix_([i("carbody", c) for c in ("z", "pitch", "roll")],
                                          [i("carbody", c) for c in ("z", "pitch", "roll")])]
    j_roll = body.roll_inertia_kg_m2 * math.cos(theta) ** 2 + body.yaw_inertia_kg_m2 * math.sin(theta) ** 2
    np.testing.assert_allclose(np.diag(block), [body.mass_kg, body.pitch_inertia_kg_m2, j_roll], rtol=1e-13)
    assert np.abs(block - np.diag(np.diag(block))).max() <= 1e-12 * body.pitch_inertia_kg_m2


def test_held_inertia_makes_the_eliminated_acceleration_the_constrained_one(full):
    """What the explicit solver integrates, ``M^-1 f`` with the held components zeroed, is the constrained system's
    ``M_ff^-1 f_f`` on the engine's full wagon, turned in pitch and roll and moving (mbs_models/exudyn/spatial.py:
    the held coordinates' inertia of 1e30). Without it the car body's roll is off by ~1e-3 (next test)."""
    ps = _system(full)
    y = np.zeros(2 * full.n_dof)
    n = full.n_dof
    for body, pitch, roll in (("carbody", 1e-3, 2e-3), ("bogie1", -2e-3, 1e-3), ("bogie2", 3e-3, -2e-3)):
        y[full.state_names.index(f"{body}_pitch")] = pitch
        y[full.state_names.index(f"{body}_roll")] = roll
        y[n + full.state_names.index(f"{body}_pitch")] = 0.02
        y[n + full.state_names.index(f"{body}_roll")] = -0.01
    ps.set_state(y[None, :])
    f, mass = _rhs_and_mass(ps.mbs)
    free = ps.dof_index[0]
    eliminated = np.linalg.solve(mass, f)[free]
    constrained = np.linalg.solve(mass[np.ix_(free, free)], f[free])
    scale = np.abs(constrained).max()
    assert np.abs(eliminated - constrained).max() <= 1e-13 * scale


def test_constrained_rigid_body_under_an_explicit_solver_is_not_the_constrained_body():
    """Why the car body and bogies carry a held inertia (mbs_models/exudyn/spatial.py): Exudyn's explicit solvers
    zero the constrained components of the unconstrained ``M^-1 f``, which is wrong when ``M`` couples
    them to the free ones (roll and yaw of a pitched body). Measured here on the car body's inertias."""
    body = layout(PARAMS, "full").body("carbody")
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    ground = mbs.AddObject(eii.ObjectGround())
    ground_coordinate = mbs.AddMarker(eii.MarkerNodeCoordinate(nodeNumber=mbs.AddNode(eii.NodePointGround()),
                                                               coordinate=0))
    node = mbs.AddNode(eii.NodeRigidBodyRxyz(referenceCoordinates=[0.0, 2.0, 0.0, 0.0, 0.0, 0.0]))
    obj = mbs.AddObject(eii.ObjectRigidBody(
        mass=body.mass_kg, nodeNumber=node,
        inertia=[body.roll_inertia_kg_m2, body.yaw_inertia_kg_m2, body.pitch_inertia_kg_m2, 0.0, 0.0, 0.0],
    ))
    for k in (0, 2, 4):  # x, lateral, yaw
        mk = mbs.AddMarker(eii.MarkerNodeCoordinate(nodeNumber=node, coordinate=k))
        mbs.AddObject(eii.ObjectConnectorCoordinate(markerNumbers=[ground_coordinate, mk]))
    point = mbs.AddMarker(eii.MarkerBodyPosition(bodyNumber=obj, localPosition=[5.0, 0.0, 0.85]))
    fixed = mbs.AddMarker(eii.MarkerBodyPosition(bodyNumber=ground, localPosition=[5.0, 2.0, 0.85]))
    mbs.AddObject(eii.ObjectConnectorCartesianSpringDamper(markerNumbers=[fixed, point], stiffness=[0, 1e6, 0]))
    mbs.Assemble()
    q = np.array([0.0, -0.01, 0.0, 2e-3, 0.0, -1e-3])  # 2 mrad roll, 1 mrad pitch
    v = np.array([0.0, 0.0, 0.0, 1e-2, 0.0, -2e-2])  # roll and pitch rates [rad/s]
    for config in (exu.ConfigurationType.Initial, exu.ConfigurationType.Current):
        mbs.systemData.SetODE2Coordinates(q, configuration=config)
        mbs.systemData.SetODE2Coordinates_t(v, configuration=config)
    f, mass = _rhs_and_mass(mbs)
    free = [1, 3, 5]
    constrained = np.linalg.solve(mass[np.ix_(free, free)], f[free])
    eliminated = np.linalg.solve(mass, f)[free]  # what the explicit solver integrates
    error = abs(eliminated[1] - constrained[1]) / abs(constrained[1])
    print(f"roll acceleration of the eliminated rigid body: relative error {error:.3g}")
    assert error > 100 * TOL.time_history


# -- the 3D system on a planar layout ----------------------------------------------------------------------


def test_spatial_system_builds_the_half_layout_as_the_planar_system_does(half):
    """The 3D builder on the half layout (rigid bodies in bounce and pitch) against the planar one: 0.5 s."""
    lay = half.layout
    track = wagon_track(PARAMS, lay)
    y0 = half.static_equilibrium().state()
    states = []
    for cls in (PlanarSystem, SpatialSystem):
        ps = cls(PARAMS, lay, track, n_copies=1, contact_function="symbolic", speed_m_s=SPEED, flat_track=False)
        ps.set_state(y0[None, :])
        period = half.track.period(SPEED)
        grid = StepGrid(period / steps_per_period(period, half.solver.max_step_s))
        ok, message = ChunkSolver(half.solver, grid).run(ps.mbs, 0.0, 0.5)
        assert ok, message
        states.append(ps.get_state()[0])
    scale = np.abs(states[0]).max()
    # round-off: the two builds place the same forces at the same points (measured ~1e-14)
    assert np.abs(states[1] - states[0]).max() <= 1e-12 * scale


# -- identical rails: the full wagon is the half wagon -----------------------------------------------------


def test_static_equilibrium_reduces_to_the_half_wagon(full, half):
    eq_f, eq_h = full.static_equilibrium(), half.static_equilibrium()
    assert eq_f.status.ok and eq_h.status.ok, (eq_f.message, eq_h.message)
    sym = _symmetric(full)[: half.n_dof]
    # round-off of two Newton solutions (measured 2e-15 m); TOL.static is 1e-8 relative
    np.testing.assert_allclose(eq_f.q[sym], eq_h.q, rtol=1e-12, atol=1e-14)
    assert np.abs(eq_f.q[_roll(full)[: 7]]).max() <= 1e-14
    pairs = eq_f.contact_forces[0::2] + eq_f.contact_forces[1::2]
    np.testing.assert_allclose(pairs, eq_h.contact_forces, rtol=1e-12)


def test_modes_contain_the_half_modes_and_seven_roll_modes(full, half):
    """Every half mode is a full mode (symmetric shape, no roll); the 7 others are roll modes (no bounce)."""
    m_f, m_h = full.linear_modes(), half.linear_modes()
    assert m_f.frequencies_hz.size == 17
    roll = _roll(full)[:7]
    sym = _symmetric(full)[: half.n_dof]
    rollness = np.abs(m_f.shapes[roll, :]).max(axis=0)
    symmetric = rollness < 1e-6
    assert symmetric.sum() == half.n_dof
    # ENGINE_TOL for modes (Exudyn's linearisation differentiates numerically, ~1e-7 relative)
    lam_f = np.sort_complex(m_f.eigenvalues[symmetric])
    lam_h = np.sort_complex(m_h.eigenvalues)
    np.testing.assert_allclose(lam_f, lam_h, rtol=TOL.modes_frequency)
    assert np.abs(m_f.shapes[np.ix_(sym, ~symmetric)]).max() < 1e-6  # the roll modes do not bounce or pitch


@pytest.mark.slow
def test_20s_run_reduces_to_the_half_wagon_and_roll_stays_zero(full, half):
    """20 s at 100 km/h from static equilibrium (~1 min: the full wagon costs ~20 half wagons per step)."""
    t_eval = np.linspace(0.0, 20.0, 201)
    tr_f = full.simulate(full.static_equilibrium().state(), t_eval, SPEED)
    tr_h = half.simulate(half.static_equilibrium().state(), t_eval, SPEED)
    assert tr_f.status.ok and tr_h.status.ok, (tr_f.message, tr_h.message)
    scale = np.abs(tr_h.y).max(axis=0)
    err = np.abs(tr_f.y[:, _symmetric(full)] - tr_h.y).max(axis=0) / np.maximum(scale, 1e-300)
    assert err.max() <= 1e-10  # round-off (measured 1.5e-13 over 2 s); ENGINE_TOL is 1e-6
    assert np.all(tr_f.y[:, _roll(full)] == 0.0)  # left and right forces are bit-for-bit equal
    pairs = tr_f.contact_forces[:, 0::2] + tr_f.contact_forces[:, 1::2]
    assert np.abs(pairs - tr_h.contact_forces).max() <= 1e-10 * np.abs(tr_h.contact_forces).max()


@pytest.mark.slow
def test_100kmh_orbit_of_the_half_wagon_is_a_full_wagon_orbit(full, half):
    """The half wagon's FD-central orbit, embedded with zero roll, is a fixed point of the full period map.

    The full shooting's own Jacobian costs 69 copies for a period (~80 s per Newton step); the fixed-point
    residual of one period (one copy) is what "the same orbit" means, and it is the half's own residual.
    """
    T, n0 = first_periodic_section(half, SPEED)
    seed, status, message = seed_from_static(half, SPEED, 20)
    assert status.ok, message
    orbit = shoot_orbit(half, SPEED, seed, monodromy="fd-central")
    assert orbit.converged, orbit.message
    x = _embed(full, orbit.poincare_state)
    image = full.flow(x[None, :], n0 * T, T, SPEED)
    assert image.status.ok, image.message
    y = image.y[0]
    scale = np.abs(orbit.poincare_state).max()
    assert np.abs(y - x).max() <= max(orbit.residual, 1e-10 * scale)
    assert np.all(y[_roll(full)] == 0.0)


# -- unequal rails: Exudyn vs reference/exact --------------------------------------------------------------

UNEQUAL = ("paper-antiphase-rails", "paper-right-rail-flat")


@pytest.fixture(scope="module", params=UNEQUAL)
def unequal(request):
    params = load_preset(request.param)
    return mbs_models.exudyn.build_model(params, "full"), reference_ode.build_model(params, "full", kinematics="exact")


def test_unequal_rails_static_and_modes_match_reference_exact(unequal):
    exu_model, ref = unequal
    eq_x, eq_r = exu_model.static_equilibrium(), ref.static_equilibrium()
    assert eq_x.status.ok and eq_r.status.ok, (eq_x.message, eq_r.message)
    scale = np.abs(eq_r.q).max()
    assert np.abs(eq_x.q - eq_r.q).max() <= TOL.static * scale
    m_x, m_r = exu_model.linear_modes(), ref.linear_modes()
    np.testing.assert_allclose(m_x.frequencies_hz, m_r.frequencies_hz, rtol=TOL.modes_frequency)
    np.testing.assert_allclose(m_x.damping_ratios, m_r.damping_ratios, atol=TOL.modes_damping)


@pytest.mark.slow
def test_unequal_rails_20s_run_matches_reference_exact_and_rolls(unequal):
    """20 s at 100 km/h: pure engine error (both RK4 on the grid T/N), and the rails excite roll."""
    exu_model, ref = unequal
    t_eval = np.linspace(0.0, 20.0, 201)
    tr_x = exu_model.simulate(exu_model.static_equilibrium().state(), t_eval, SPEED)
    tr_r = ref.simulate(ref.static_equilibrium().state(), t_eval, SPEED)
    assert tr_x.status.ok and tr_r.status.ok, (tr_x.message, tr_r.message)
    scale = np.abs(tr_r.y).max(axis=0)
    err = np.abs(tr_x.y - tr_r.y).max(axis=0) / np.maximum(scale, 1e-300)
    print(f"20 s engine error, max over coordinates (of each one's range): {err.max():.3g}")
    assert err.max() <= TOL.time_history
    assert np.abs(tr_x.y[:, _roll(exu_model)[:7]]).max() > 1e-6  # roll is excited [rad]


@pytest.mark.slow
def test_unequal_rails_orbit_and_floquet_multipliers_match_reference_exact(unequal):
    """The 100 km/h period-1 orbit and its multipliers, both engines by central differences (the study's engine
    comparison: the FD method error cancels), at the planar engine tolerances. About 200 s per preset for Exudyn's
    69 copies (benchmarks workload 8)."""
    from comparison.dynamics.orbits import match_multipliers

    orbits = []
    for model in unequal:
        seed, status, message = seed_from_static(model, SPEED, 20)
        assert status.ok, message
        orbit = shoot_orbit(model, SPEED, seed, monodromy="fd-central")
        assert orbit.converged, orbit.message
        orbits.append(orbit)
    ox, orr = orbits
    ref = unequal[1]
    T, n0 = first_periodic_section(ref, SPEED)
    profile = ref.simulate(orr.poincare_state, n0 * T + np.linspace(0.0, T, 129), SPEED, t0=n0 * T)
    # the study's measure (metrics.relative_max_difference: each coordinate's range, at least RANGE_REL_FLOOR of
    # the largest; on the antiphase orbit the car body's bounce rate moves 5e-9 m/s and differs by round-off)
    orbit_error = relative_max_difference(ox.poincare_state, orr.poincare_state, np.ptp(profile.y, axis=0))
    floquet_error = match_multipliers(ox.multipliers, orr.multipliers)
    print(f"orbit {orbit_error:.3g} of range, multipliers {floquet_error:.3g}")
    assert orbit_error <= TOL.orbit
    assert floquet_error <= TOL.floquet
    assert np.max(np.abs(orr.poincare_state[_roll(ref)[:7]])) > 1e-6  # a rolling orbit
