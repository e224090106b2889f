"""The full 3D wagon (docs/model.md §2.5): its layout, its rails, and the reference engine's equations."""

import numpy as np
import pytest

from wagon import layout as wl
from wagon.model import SolverSettings, contact_names, dof_names, n_wheels, state_names
from wagon.parameters import load_preset
from wagon.track import wagon_track

PAPER = load_preset("paper")
SPEED = 100 / 3.6  # m/s

#: docs/model.md §2.5, typed from the text (not from the code).
FULL_NAMES = (
    "carbody_z", "carbody_pitch", "carbody_roll",
    "bogie1_z", "bogie1_pitch", "bogie1_roll",
    "bogie2_z", "bogie2_pitch", "bogie2_roll",
    "wheelset1_z", "wheelset1_roll", "wheelset2_z", "wheelset2_roll",
    "wheelset3_z", "wheelset3_roll", "wheelset4_z", "wheelset4_roll",
)
FULL_CONTACTS = tuple(f"contact{i}_{side}" for i in range(1, 5) for side in ("left", "right"))


def test_full_layout_names_and_counts():
    lay = wl.layout(PAPER, "full")
    assert lay.dof_names == dof_names("full") == FULL_NAMES and lay.n_dof == 17
    assert lay.contact_names == contact_names("full") == FULL_CONTACTS and n_wheels("full") == 8
    assert state_names("full")[17:] == tuple(f"{n}_dot" for n in FULL_NAMES)


def test_full_layout_is_the_half_layout_split_left_and_right():
    half, full = wl.layout(PAPER, "half"), wl.layout(PAPER, "full")
    geo = PAPER.geometry
    for hb, fb in zip(half.bodies, full.bodies, strict=True):
        assert (fb.name, fb.role, fb.s_m, fb.mass_kg, fb.pitch_inertia_kg_m2) == (
            hb.name, hb.role, hb.s_m, hb.mass_kg, hb.pitch_inertia_kg_m2)
    assert full.body("carbody").roll_inertia_kg_m2 == 9.03e5 and full.body("carbody").yaw_inertia_kg_m2 == 9.93e7
    assert full.body("bogie2").yaw_inertia_kg_m2 == 1.257e3 and full.body("wheelset3").roll_inertia_kg_m2 == 600.0
    assert full.body("wheelset3").coordinates == ("z", "roll")
    assert full.body("bogie1").coordinates == ("z", "pitch", "roll")
    assert len(full.suspensions) == 2 * len(half.suspensions)
    for i, hs in enumerate(half.suspensions):
        primary = hs.name.startswith("primary")
        b = geo.primary_lateral_semi_spacing_m if primary else geo.secondary_lateral_semi_spacing_m
        for fs, side, y in zip(full.suspensions[2 * i : 2 * i + 2], ("left", "right"), (b, -b), strict=True):
            assert fs.name == f"{hs.name}_{side}"
            assert (fs.upper.body, fs.upper.s_m, fs.upper.y_m) == (hs.upper.body, hs.upper.s_m, y)
            assert (fs.lower.body, fs.lower.s_m, fs.lower.y_m) == (hs.lower.body, hs.lower.s_m, y)
            assert (fs.stiffness_n_per_m, fs.damping_n_s_per_m) == (hs.stiffness_n_per_m / 2, hs.damping_n_s_per_m / 2)
    for i, hc in enumerate(half.contacts):
        for fc, side, y in zip(full.contacts[2 * i : 2 * i + 2], ("left", "right"), (0.75, -0.75), strict=True):
            assert (fc.wheelset, fc.rail, fc.offset_m, fc.hertz_scale) == (hc.wheelset, side, hc.offset_m, 0.5)
            assert (fc.point.s_m, fc.point.y_m) == (0.0, y)


def test_full_track_rails_from_the_parameters():
    lay = wl.layout(PAPER, "full")
    same = wagon_track(PAPER, lay)
    assert same.rails_identical and same.wheel_rails == ("left", "right") * 4
    anti = wagon_track(load_preset("paper-antiphase-rails"), lay)
    assert anti.right.start_m == 5.4 and anti.right.depth_m == anti.left.depth_m
    x = np.linspace(6.0, 30.0, 13)
    # half a wavelength apart: the two dips alternate, their sum is the constant depth
    np.testing.assert_allclose(anti.eta(x, "left") + anti.eta(x, "right"), PAPER.track.irregularity_depth_m, rtol=1e-12)
    assert anti.period(SPEED) == PAPER.track.irregularity_wavelength_m / SPEED
    assert anti.periodic_from_s(SPEED) == pytest.approx((10.0 + 5.4) / SPEED, rel=1e-14)
    flat = wagon_track(load_preset("paper-right-rail-flat"), lay)
    assert np.all(flat.eta(x, "right") == 0.0) and np.any(flat.eta(x, "left") > 0.0)
    with pytest.raises(ValueError, match="rails differ"):
        anti.centre_line()  # the planar models' one rail does not exist on unequal rails


# -- the reference engine's full model -----------------------------------------------------------------

import reference_ode  # noqa: E402
from comparison.dynamics.orbits import shoot_orbit  # noqa: E402

#: The full wagon's reference kernels (17 DOF, both kinematics, RK4, DOP853, tangent): their first
#: compilation alone is over a minute, so the full model's own tests run in the integration tier.
pytestmark = pytest.mark.integration

KINEMATICS = ("paper", "exact")


def _models(kin, preset="paper"):
    p = load_preset(preset)
    return reference_ode.build_model(p, "half", kinematics=kin), reference_ode.build_model(p, "full", kinematics=kin)


def _full(kin, preset="paper"):
    return reference_ode.build_model(load_preset(preset), "full", kinematics=kin)


def _half_part(full_model, half_model, y):
    """The full state's coordinates (and velocities) that the half model has, in the half model's order."""
    names = full_model.state_names
    return np.asarray(y)[..., [names.index(n) for n in half_model.state_names]]


def _roll_part(full_model, y):
    """The roll columns (and roll rates, for states) of ``y``: shape (..., 7) for q, (..., 14) for states."""
    y = np.asarray(y)
    names = full_model.state_names if y.shape[-1] == 2 * full_model.n_dof else full_model.layout.dof_names
    return y[..., [i for i, n in enumerate(names) if "roll" in n]]


def _pair_sum(forces):
    """Each wheelset's left + right contact force, shape (..., 4)."""
    f = np.asarray(forces)
    return f[..., 0::2] + f[..., 1::2]


@pytest.mark.parametrize("kin", KINEMATICS)
def test_full_static_state_on_identical_rails_is_the_half_models(kin):
    half, full = _models(kin)
    eh, ef = half.static_equilibrium().checked(), full.static_equilibrium().checked()
    np.testing.assert_allclose(_half_part(full, half, np.r_[ef.q, ef.q * 0]), np.r_[eh.q, eh.q * 0], rtol=1e-12,
                               atol=1e-15)
    assert np.all(_roll_part(full, np.r_[ef.q, ef.q * 0]) == 0.0)
    np.testing.assert_array_equal(ef.contact_forces[0::2], ef.contact_forces[1::2])  # left = right
    np.testing.assert_allclose(_pair_sum(ef.contact_forces), eh.contact_forces, rtol=1e-12)


@pytest.mark.parametrize("kin", KINEMATICS)
def test_full_modes_contain_the_half_models_and_seven_roll_modes(kin):
    half, full = _models(kin)
    mh, mf = half.linear_modes(), full.linear_modes()
    fh, ff = np.sort(mh.frequencies_hz), np.sort(mf.frequencies_hz)
    assert ff.size == 17 and fh.size == 10
    rest = list(ff)
    for f in fh:  # every half-model frequency is a full-model one
        i = int(np.argmin(np.abs(np.array(rest) - f)))
        assert abs(rest[i] - f) <= 1e-9 * f, (f, rest[i])
        rest.pop(i)
    # the other seven are the roll modes: their shapes move roll coordinates only
    roll_rows = [i for i, n in enumerate(full.layout.dof_names) if n.endswith("roll")]
    for f in rest:
        j = int(np.argmin(np.abs(mf.frequencies_hz - f)))
        shape = np.abs(mf.shapes[:, j])
        assert np.sum(shape[roll_rows] ** 2) >= (1 - 1e-12) * np.sum(shape**2), f


@pytest.mark.parametrize("kin", KINEMATICS)
def test_full_20_s_run_on_identical_rails_is_the_half_models_and_roll_stays_zero(kin):
    half, full = _models(kin)
    t = np.linspace(0.0, 20.0, 401)
    th = half.simulate(half.static_equilibrium().state(), t, SPEED)
    tf = full.simulate(full.static_equilibrium().state(), t, SPEED)
    assert th.status.ok and tf.status.ok
    ref = th.y - th.y[0]
    err = np.max(np.abs(_half_part(full, half, tf.y) - th.y), axis=0) / np.maximum(np.ptp(th.y, axis=0), 1e-300)
    assert np.max(err) < 1e-9, np.max(err)
    assert np.all(_roll_part(full, tf.y) == 0.0)
    np.testing.assert_allclose(_pair_sum(tf.contact_forces), th.contact_forces, rtol=1e-9, atol=1e-9 * np.ptp(ref))
    np.testing.assert_allclose(_half_part(full, half, np.c_[tf.accelerations, tf.accelerations])[:, :10],
                               th.accelerations, rtol=1e-7, atol=1e-7 * np.max(np.abs(th.accelerations)))


@pytest.mark.parametrize("kin", KINEMATICS)
def test_full_100_kmh_orbit_on_identical_rails_is_the_half_models(kin):
    half, full = _models(kin)
    oh = shoot_orbit(half, SPEED, half.static_equilibrium().state())
    of = shoot_orbit(full, SPEED, full.static_equilibrium().state())
    assert oh.converged and of.converged
    scale = np.maximum(np.abs(oh.poincare_state), 1e-6)
    assert np.max(np.abs(_half_part(full, half, of.poincare_state) - oh.poincare_state) / scale) < 1e-8
    assert np.all(_roll_part(full, of.poincare_state) == 0.0)
    # the half model's Floquet multipliers are among the full model's
    mf = of.multipliers
    for mu in oh.multipliers:
        assert np.min(np.abs(mf - mu)) < 1e-7, mu


def _random_state(full, rng, angle):
    """A state near static equilibrium with angles and rates of order ``angle``."""
    y = full.static_equilibrium().state().copy()
    n = full.n_dof
    is_angle = np.array([n_.endswith(("pitch", "roll")) for n_ in full.layout.dof_names])
    y[:n] += rng.uniform(-1, 1, n) * np.where(is_angle, angle, 1e-3)
    y[n:] += rng.uniform(-1, 1, n) * np.where(is_angle, 10 * angle, 1e-2)
    return y


@pytest.mark.parametrize("kin", KINEMATICS)
def test_full_jacobian_is_the_derivative_of_the_right_hand_side(kin):
    full = _full(kin, "paper-antiphase-rails")
    rng = np.random.default_rng(7)
    y = _random_state(full, rng, 0.2)
    t = 1.3
    J = full.jacobian(t, y, SPEED)
    fd = np.empty_like(J)
    for j in range(y.size):
        h = 1e-6 * max(1.0, abs(y[j]))
        e = np.zeros(y.size)
        e[j] = h
        fd[:, j] = (full.rhs(t, y + e, SPEED) - full.rhs(t, y - e, SPEED)) / (2 * h)
    scale = np.max(np.abs(J), axis=1, keepdims=True)
    assert np.max(np.abs(J - fd) / scale) < 1e-6


def test_full_exact_and_paper_agree_to_second_order_in_the_angles():
    paper, exact = _full("paper"), _full("exact")
    rng = np.random.default_rng(3)
    base = _random_state(exact, rng, 1.0)
    y_static = exact.static_equilibrium().state()
    diffs = []
    for eps in (1e-2, 5e-3, 2.5e-3):
        y = y_static + eps * (base - y_static)
        diffs.append(np.max(np.abs(exact.rhs(0.0, y, SPEED) - paper.rhs(0.0, y, SPEED))))
    ratios = np.array(diffs[:-1]) / np.array(diffs[1:])
    # halving the angles (and rates) divides the difference by 4 at least: O(angle^2). Measured: by ~8-9,
    # O(angle^3), since about an equilibrium the O(angle^2) terms (static force times 1 - cos) sum to the
    # static moments, which vanish
    assert np.all(ratios > 3.6) and np.all(ratios < 10.0), ratios


def _energy(full, y, damped=False):
    """Kinetic + gravity + spring + Hertz energy [J] of a full-model state (flat track)."""
    kin = full.kinematics
    lay = full.layout
    n = full.n_dof
    q, v = y[:n], y[n:]

    def get(body, c, arr):
        i = lay.dof_index(body, c)
        return arr[i] if i >= 0 else 0.0

    def u(point):
        if point.is_ground:
            return 0.0
        z, th, ph = (get(point.body, c, q) for c in ("z", "pitch", "roll"))
        if kin == "paper":
            return z + point.s_m * th + point.y_m * ph
        return z + point.s_m * np.sin(th) * np.cos(ph) + point.y_m * np.sin(ph)

    g = full.params.environment.gravity_m_per_s2
    e = 0.0
    for b in lay.bodies:
        zd, td, pd = (get(b.name, c, v) for c in ("z", "pitch", "roll"))
        th = get(b.name, "pitch", q)
        roll_inertia = b.roll_inertia_kg_m2
        if kin == "exact" and "pitch" in b.coordinates and "roll" in b.coordinates:
            roll_inertia = b.roll_inertia_kg_m2 * np.cos(th) ** 2 + b.yaw_inertia_kg_m2 * np.sin(th) ** 2
        e += 0.5 * (b.mass_kg * zd**2 + b.pitch_inertia_kg_m2 * td**2 + roll_inertia * pd**2)
        e -= b.mass_kg * g * get(b.name, "z", q)
    for s in lay.suspensions:
        e += 0.5 * s.stiffness_n_per_m * (u(s.upper) - u(s.lower)) ** 2
    G = full.params.hertz_coefficient
    for c in lay.contacts:
        d = max(u(c.point), 0.0)
        e += c.hertz_scale * 0.4 * d**2.5 / G**1.5
    return e


@pytest.mark.parametrize("kin", KINEMATICS)
def test_full_energy_is_conserved_without_damping(kin):
    """Gravity, springs and Hertz only (flat track, no damping): the equations conserve T + V.

    Pitch and roll of the car body and bogies move together, so the exact kinematics' roll-pitch coupling
    (configuration-dependent roll inertia, velocity terms) is exercised: a wrong term breaks the balance.
    A small step: RK4's own dissipation, ~(omega h)^6 / 144 per step, is 4e-5 of the energy over 2 s at
    1e-4 s (wheel hop at 326 Hz) and 5e-10 at 2.5e-5 s (measured; DOP853 at rtol 1e-12: 5e-14).
    """
    p = load_preset("paper").replace({
        "track.irregularity_depth_m": 0.0, "primary.damping_n_s_per_m": 0.0, "secondary.damping_n_s_per_m": 0.0})
    full = reference_ode.build_model(p, "full", kinematics=kin, solver=SolverSettings(max_step_s=2.5e-5))
    y0 = full.static_equilibrium().state().copy()
    n = full.n_dof
    for i, name in enumerate(full.layout.dof_names):
        if name.startswith(("carbody", "bogie")) and name.endswith(("pitch", "roll")):
            y0[i] += 0.01 if name.startswith("carbody") else 0.002
            y0[n + i] += 0.05
        elif name.endswith("roll"):
            y0[n + i] += 0.01
    traj = full.simulate(y0, np.linspace(0.0, 2.0, 41), SPEED)
    assert traj.status.ok and np.all(traj.contact_forces > 0.0)
    energies = np.array([_energy(full, y) for y in traj.y])
    exchanged = energies[0] - _energy(full, np.r_[y0[:n], np.zeros(n)])  # the initial kinetic energy [J]
    assert np.max(np.abs(energies - energies[0])) < 1e-8 * exchanged
    assert np.ptp(_roll_part(full, traj.y[:, :n])[:, 0]) > 1e-2  # the car body rolls by tens of mrad


@pytest.mark.parametrize("preset", ["paper-antiphase-rails", "paper-right-rail-flat"])
def test_unequal_rails_excite_roll(preset):
    full = _full("exact", preset)
    t = np.linspace(0.0, 3.0, 301)
    traj = full.simulate(full.static_equilibrium().state(), t, SPEED)
    assert traj.status.ok
    roll = _roll_part(full, traj.y[:, :17])
    assert np.max(np.abs(roll[:, 3:])) > 1e-3  # wheelset roll of mrad from a dip of 11.2 mm over 1.5 m
    left, right = traj.contact_forces[:, 0::2], traj.contact_forces[:, 1::2]
    assert np.max(np.abs(left - right)) > 0.01 * np.max(left)


def test_full_adaptive_integrators_agree_with_rk4():
    p = load_preset("paper-right-rail-flat")
    t = np.linspace(0.0, 1.0, 11)
    runs = {}
    for method in ("rk4", "dop853-numba", "dop853"):
        solver = SolverSettings(method=method, rtol=1e-10, atol=1e-12)
        m = reference_ode.build_model(p, "full", kinematics="exact", solver=solver)
        runs[method] = m.simulate(m.static_equilibrium().state(), t, SPEED)
        assert runs[method].status.ok
    span = np.maximum(np.ptp(runs["dop853"].y, axis=0), 1e-12)  # each coordinate's range (roll: ~1e-2 rad)

    def error(a, b):
        return np.max(np.abs(runs[a].y - runs[b].y) / span)

    # the compiled DOP853 and scipy's at the same tolerance; RK4 at 1e-4 s within its error (model docstring)
    assert error("dop853-numba", "dop853") < 1e-7
    assert error("rk4", "dop853") < 1e-5
