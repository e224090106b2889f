"""The reference's lateral kinds (docs/model.md §7) against answers known without them.

- linearised, the small-angle (paper) kinematics is exactly the textbook model of docs/model.md §7.6;
- the exact Jacobian and tangent flow against finite differences, across the flange's kinks;
- RK4 keeps order 4 through flange contact (the kinks are located, docs/analyses.md §11.4); stepping across them
  (``solver.method = "rk4-stepped"``, an engine's integrator) is RK4 on the kinked field, stage by stage;
- Klingel's kinematic wavelength of a free wheelset with rigid-rolling creep coefficients;
- the linear wheelset's critical speed against the Routh-Hurwitz boundary of its characteristic quartic
  (Wickens' closed-form route), computed symbolically;
- the creep law's limits: Kalker's linear law at small creepage, ``mu N0`` at full sliding, C1 at ``beta = 3``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp
from scipy.optimize import brentq

from comparison.pipeline.registry import BASELINE_ENGINE, engine_names
from comparison.pipeline.registry import build_model as build_engine_model
from reference_ode import build_model
from wagon.creep import flange_force, wheelset_creep
from wagon.model import SolverSettings, kmh_to_m_s
from wagon.parameters import load_preset

#: Two engines integrating the same field with the same RK4 stages differ by round-off only: measured 1e-14 of the
#: motion over 1 s through flange contact (the engines' own lateral tests bound their same-step runs by 1e-13).
STEPPED_RTOL = 1.0e-13


@pytest.fixture(scope="module")
def cooperrider():
    return load_preset("cooperrider")


def textbook_matrices(lat, speed: float, kind: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``M, C, K`` of docs/model.md §7.6's linear equations, written out by hand from the design."""
    a = lat.semi_wheelbase_m
    kpy, kpx, dp = lat.primary_lateral_stiffness_n_per_m, lat.primary_longitudinal_stiffness_n_per_m, \
        lat.primary_semi_spacing_m
    cpy, cpx = lat.primary_lateral_damping_n_s_per_m, lat.primary_longitudinal_damping_n_s_per_m
    f11, f22 = lat.longitudinal_creep_coefficient_n, lat.lateral_creep_coefficient_n
    r0, l, lam = lat.rolling_radius_m, lat.contact_half_gauge_m, lat.conicity
    wheelsets = ((0, a), (1, -a)) if kind == "bogie" else ((0, 0.0),)
    n = 6 if kind == "bogie" else 2
    K = np.zeros((n, n))
    C = np.zeros((n, n))
    for j, e in wheelsets:
        iy, ip = 2 * j, 2 * j + 1
        rel_y = np.zeros(n)
        rel_y[iy] = 1.0
        rel_psi = np.zeros(n)
        rel_psi[ip] = 1.0
        if kind == "bogie":
            rel_y[4], rel_y[5] = -1.0, -e
            rel_psi[5] = -1.0
        for mat, lateral, yaw in ((K, kpy, 2 * kpx * dp**2), (C, cpy, 2 * cpx * dp**2)):
            mat[iy] += lateral * rel_y
            mat[ip] += yaw * rel_psi
            if kind == "bogie":
                mat[4] -= lateral * rel_y
                mat[5] -= e * lateral * rel_y + yaw * rel_psi
        K[iy, ip] -= 2 * f22
        C[iy, iy] += 2 * f22 / speed
        K[ip, iy] += 2 * f11 * l * lam / r0
        C[ip, ip] += 2 * f11 * l * l / speed
    masses = [lat.wheelset_mass_kg, lat.wheelset_yaw_inertia_kg_m2] * len(wheelsets)
    if kind == "bogie":
        K[4, 4] += lat.secondary_lateral_stiffness_n_per_m
        C[4, 4] += lat.secondary_lateral_damping_n_s_per_m
        K[5, 5] += 2 * lat.secondary_longitudinal_stiffness_n_per_m * lat.secondary_semi_spacing_m**2
        C[5, 5] += 2 * lat.secondary_longitudinal_damping_n_s_per_m * lat.secondary_semi_spacing_m**2
        masses += [lat.bogie_mass_kg, lat.bogie_yaw_inertia_kg_m2]
    return np.diag(masses), C, K


@pytest.mark.parametrize("kind", ["wheelset", "bogie"])
def test_paper_kinematics_linearised_is_the_textbook_model(cooperrider, kind):
    model = build_model(cooperrider, kind, kinematics="paper")
    for speed in (10.0, 55.0, 180.0):
        M, C, K = textbook_matrices(cooperrider.lateral, speed, kind)
        n = M.shape[0]
        expected = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
        got = model.vector_field_jacobian(model.equilibrium(speed), speed)
        assert np.max(np.abs(got - expected)) <= 1e-12 * np.max(np.abs(expected))
        # both kinematics agree to first order about the centred motion
        exact = build_model(cooperrider, kind, kinematics="exact")
        assert np.max(np.abs(exact.vector_field_jacobian(exact.equilibrium(speed), speed) - got)) \
            <= 1e-12 * np.max(np.abs(expected))


def _random_states(n_dof: int, rng: np.random.Generator, count: int) -> list[np.ndarray]:
    """States inside the flange band, beyond it on either side and with saturated creep."""
    states = []
    for k in range(count):
        y = rng.normal(size=2 * n_dof) * np.r_[np.full(n_dof, 4e-3), np.full(n_dof, 0.1)]
        y[0] = (-1.0) ** k * (0.004 + 0.004 * k)  # wheelset1 from inside the band to 7 mm beyond it
        states.append(y)
    return states


@pytest.mark.parametrize("kinematics", ["paper", "exact"])
@pytest.mark.parametrize("kind", ["wheelset", "bogie"])
def test_jacobian_is_the_derivative_of_the_vector_field(cooperrider, kind, kinematics):
    model = build_model(cooperrider, kind, kinematics=kinematics)
    rng = np.random.default_rng(3)
    for y in _random_states(model.n_dof, rng, 4):
        for speed in (20.0, 90.0):
            jac = model.vector_field_jacobian(y, speed)
            fd = np.empty_like(jac)
            for j in range(y.size):
                h = 1e-7 * max(abs(y[j]), 1e-3)
                e = np.zeros(y.size)
                e[j] = h
                fd[:, j] = (model.vector_field(y + e, speed) - model.vector_field(y - e, speed)) / (2 * h)
            assert np.max(np.abs(jac - fd)) <= 1e-6 * np.max(np.abs(jac)), (y, speed)


@pytest.mark.parametrize("kinematics", ["paper", "exact"])
def test_tangent_flow_is_the_derivative_of_the_flow_across_the_flange(cooperrider, kinematics):
    """Over 0.25 s of hunting that strikes and leaves the flanges, ``flow_tangent``'s ``Q`` is the central
    difference of ``flow``: the kinks are crossed on the located surface, so the map is smooth piecewise and its
    derivative the tangent's."""
    model = build_model(cooperrider, "bogie", kinematics=kinematics)
    speed = 70.0
    start = np.zeros(12)
    start[0] = 5e-3
    x = model.simulate(start, np.array([0.0, 3.0]), speed).y[-1]
    grid = model.simulate(x, np.linspace(0.0, 0.25, 251), speed)
    assert np.max(np.abs(grid.y[:, 0])) > cooperrider.lateral.flange_clearance_m  # the flange is struck
    tangent = model.flow_tangent(x, 0.0, 0.25, speed, np.eye(12))
    assert tangent.status.ok
    h = 1e-6 * np.maximum(np.abs(x), 1e-3)
    rows = np.vstack([x + np.diag(h), x - np.diag(h)])
    fd = model.flow(rows, 0.0, 0.25, speed).y
    jac = (fd[:12] - fd[12:]).T / (2 * h)
    assert np.max(np.abs(jac - tangent.Q)) <= 1e-6 * np.max(np.abs(tangent.Q))
    np.testing.assert_allclose(tangent.y, model.flow(x[None], 0.0, 0.25, speed).y[0], rtol=0, atol=1e-15)


def test_rk4_keeps_order_four_through_flange_contact(cooperrider):
    """The fitted order of the end-state error over halved steps, against a run at a quarter of the finest step,
    on a hunting motion that strikes both flanges: ~4 with the kinks located (a step straddling a kink would make
    it ~2)."""
    speed = 70.0
    start = np.zeros(12)
    start[0] = 5e-3
    base = build_model(cooperrider, "bogie", kinematics="exact")
    x = base.simulate(start, np.array([0.0, 3.0]), speed).y[-1]
    steps = np.array([8e-4, 4e-4, 2e-4, 1e-4])

    def end(h: float) -> np.ndarray:
        model = build_model(cooperrider, "bogie", kinematics="exact", solver=SolverSettings(max_step_s=h))
        return model.flow(x[None], 0.0, 0.4, speed).y[0]

    truth = end(2.5e-5)
    errors = np.array([np.max(np.abs(end(h) - truth)) for h in steps])
    order = np.polyfit(np.log(steps), np.log(errors), 1)[0]
    assert 3.7 <= order <= 4.3, (errors, order)


def _rk4_step_of_the_kinked_field(model, y, speed, h):
    """One classical RK4 step, each stage's field evaluated on its own state's side of the kinks (``vector_field``
    flags its state's side): what an integrator without event location computes, written out."""
    k1 = model.vector_field(y, speed)
    k2 = model.vector_field(y + 0.5 * h * k1, speed)
    k3 = model.vector_field(y + 0.5 * h * k2, speed)
    k4 = model.vector_field(y + h * k3, speed)
    return y + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def test_stepping_across_the_kinks_is_rk4_on_the_kinked_field(cooperrider):
    """A step from just beyond the clearance into the band straddles the kink: stepped, it is the written-out RK4
    step of the kinked field to round-off (measured 0-2e-17), located it is not (split at the crossing, 1e-7 of a
    0.1 m/s state); a run that crosses no kink is the same bit for bit either way."""
    located = build_model(cooperrider, "bogie", kinematics="exact")
    stepped = located.stepping_across_kinks()
    assert located.locates_kinks and not stepped.locates_kinks
    assert stepped.solver.method == "rk4-stepped" and stepped.step_s == located.step_s
    h, speed, delta = located.step_s, 40.0, cooperrider.lateral.flange_clearance_m
    for fraction in (0.1, 0.5, 0.9):
        y0 = np.zeros(12)
        y0[0], y0[6] = delta + fraction * h * 0.1, -0.1
        expected = _rk4_step_of_the_kinked_field(located, y0, speed, h)
        assert expected[0] < delta  # the step ends inside the band
        got = stepped.flow(y0[None], 0.0, h, speed).y[0]
        assert np.max(np.abs(got - expected)) <= 1e-15 * np.max(np.abs(expected))
        assert np.max(np.abs(located.flow(y0[None], 0.0, h, speed).y[0] - expected)) > 1e-9
        tangent = stepped.flow_tangent(y0, 0.0, h, speed, np.eye(12))
        assert tangent.status.ok and np.max(np.abs(tangent.y - got)) <= 1e-15 * np.max(np.abs(got))
    y0 = np.zeros(12)
    y0[0] = 1e-3
    t_eval = np.linspace(0.0, 1.0, 101)
    np.testing.assert_array_equal(stepped.simulate(y0, t_eval, speed).y, located.simulate(y0, t_eval, speed).y)


@pytest.mark.parametrize("engine", [e for e in engine_names() if e != BASELINE_ENGINE])
@pytest.mark.parametrize(("kind", "preset"), [("wheelset", "cooperrider-wheelset"), ("bogie", "cooperrider")])
def test_every_engine_is_the_reference_stepping_across_the_kinks(engine, kind, preset):
    """From 12 mm (beyond the 9.1 mm clearance) at 170 km/h for 1 s the run leaves the flange through its kink,
    where the located reference and an engine without event location part (measured 3e-7 wheelset, 2e-6 bogie, of
    the motion); the reference integrating as the engines do (``stepping_across_kinks``) meets each to round-off,
    its creep forces too (measured 1e-14 and below: Exudyn, MuJoCo)."""
    params = load_preset(preset)
    located = build_model(params, kind, kinematics="exact")
    model = build_engine_model(engine, params, kind, kinematics="exact")
    y0 = np.zeros(2 * model.n_dof)
    y0[0] = 12e-3
    t_eval = np.linspace(0.0, 1.0, 201)
    speed = kmh_to_m_s(170.0)
    got = model.simulate(y0, t_eval, speed)
    stepped = located.stepping_across_kinks().simulate(y0, t_eval, speed)
    scale = np.max(np.abs(stepped.y))
    assert np.max(np.abs(located.simulate(y0, t_eval, speed).y - stepped.y)) > 1e-8 * scale  # a kink is crossed
    assert np.max(np.abs(got.y - stepped.y)) <= STEPPED_RTOL * scale
    forces = np.max(np.abs(stepped.contact_forces))
    assert np.max(np.abs(got.contact_forces - stepped.contact_forces)) <= STEPPED_RTOL * forces


def test_free_wheelset_has_klingels_wavelength(cooperrider):
    """No suspension and creep coefficients large enough for rolling without slip: the kinematic oscillation's
    wavelength ``V / f`` is Klingel's ``2 pi sqrt(l r0 / lambda)`` (Klingel 1883)."""
    params = cooperrider.replace({
        "lateral.primary_lateral_stiffness_n_per_m": 0.0,
        "lateral.primary_longitudinal_stiffness_n_per_m": 0.0,
        "lateral.longitudinal_creep_coefficient_n": 1e12,
        "lateral.lateral_creep_coefficient_n": 1e12,
    })
    lat = params.lateral
    klingel = 2 * math.pi * math.sqrt(lat.contact_half_gauge_m * lat.rolling_radius_m / lat.conicity)
    model = build_model(params, "wheelset")
    for speed in (5.0, 20.0, 60.0):
        eig = np.linalg.eigvals(model.vector_field_jacobian(model.equilibrium(speed), speed))
        oscillatory = eig[eig.imag > 0]
        slowest = oscillatory[np.argmin(np.abs(oscillatory))]
        wavelength = speed / (slowest.imag / (2 * math.pi))
        assert abs(wavelength / klingel - 1.0) <= 1e-5, (speed, wavelength, klingel)
        assert abs(slowest.real) <= 1e-4 * slowest.imag  # neutrally stable: pure rolling dissipates nothing


def test_linear_wheelset_critical_speed_is_the_hurwitz_boundary(cooperrider):
    """Wickens' route: the elastically restrained wheelset's characteristic quartic ``det(M s^2 + C s + K)`` is
    stable exactly while its Hurwitz determinant ``a3 a2 a1 - a1^2 a4 - a3^2 a0`` is positive; its root in ``V``
    (symbolic, sympy) is the critical speed where the eigenvalues cross the imaginary axis (numeric, brentq)."""
    lat = cooperrider.lateral
    V, s = sp.symbols("V s", positive=True)
    m, inertia = sp.Float(lat.wheelset_mass_kg), sp.Float(lat.wheelset_yaw_inertia_kg_m2)
    f11, f22 = sp.Float(lat.longitudinal_creep_coefficient_n), sp.Float(lat.lateral_creep_coefficient_n)
    l, r0, lam = sp.Float(lat.contact_half_gauge_m), sp.Float(lat.rolling_radius_m), sp.Float(lat.conicity)
    ky = sp.Float(lat.primary_lateral_stiffness_n_per_m)
    kpsi = 2 * sp.Float(lat.primary_longitudinal_stiffness_n_per_m) * sp.Float(lat.primary_semi_spacing_m) ** 2
    char = sp.Matrix([[m * s**2 + 2 * f22 / V * s + ky, -2 * f22],
                      [2 * f11 * l * lam / r0, inertia * s**2 + 2 * f11 * l**2 / V * s + kpsi]]).det()
    a4, a3, a2, a1, a0 = sp.Poly(sp.expand(char), s).all_coeffs()
    hurwitz = sp.together(a3 * a2 * a1 - a1**2 * a4 - a3**2 * a0)
    roots = [float(r) for r in sp.Poly(sp.numer(hurwitz), V).nroots() if abs(sp.im(r)) < 1e-9 and sp.re(r) > 0]
    assert roots, "the Hurwitz determinant has no positive root in V"
    closed_form = min(roots)
    model = build_model(cooperrider, "wheelset")

    def growth(speed: float) -> float:
        return float(np.max(np.linalg.eigvals(model.vector_field_jacobian(model.equilibrium(speed), speed)).real))

    assert growth(0.9 * closed_form) < 0.0 < growth(1.1 * closed_form)
    numeric = brentq(growth, 0.9 * closed_form, 1.1 * closed_form, xtol=1e-12)
    assert abs(numeric / closed_form - 1.0) <= 1e-8, (numeric, closed_form)


def test_creep_law_limits():
    """Kalker's linear law at small creepage; at most ``mu N0`` per wheel and that bound at large creepage; ``u(beta)
    / beta`` continuous with its slope at full sliding (``beta = 3``)."""
    args = dict(r0=0.4572, l=0.716, conicity=0.05, f11=6.563e6, f22=6.563e6, mu_n0=0.15 * 66.6e3)
    y, psi, speed = 1e-9, 2e-10, 30.0  # beta ~ 1e-7: the saturation is 1 to 1e-7
    res = wheelset_creep(y, psi, 0.0, 0.0, speed, **args)
    assert res[0] == pytest.approx(2 * args["f22"] * psi, rel=1e-6)
    assert res[1] == pytest.approx(-2 * args["f11"] * args["l"] * args["conicity"] * y / args["r0"], rel=1e-6)
    big = wheelset_creep(0.0, 0.5, 0.0, 0.0, speed, **args)
    assert big[0] == pytest.approx(2 * args["mu_n0"], rel=1e-12)
    for k in range(200):
        r = wheelset_creep(1e-3 * k / 50, 1e-3 * (k % 7), 0.01 * (k % 3), 0.02 * (k % 5), speed, **args)
        for fx, fy in ((r[10], r[12]), (r[11], r[13])):
            assert math.hypot(fx, fy) <= args["mu_n0"] * (1 + 1e-12)
    # along a ray of lateral creepage, beta = 3 at psi = 3 mu N0 / f22: the force and its slope are continuous
    psi3 = 3 * args["mu_n0"] / args["f22"]
    eps = 1e-9 * psi3
    below, above = (wheelset_creep(0.0, psi3 + d, 0.0, 0.0, speed, **args) for d in (-eps, eps))
    assert abs(above[0] - below[0]) <= 1e-6 * abs(below[0])
    # the slope dY/dpsi (0 there on both sides: u'(3) = 0), against its small-creep value 2 f22
    assert abs(above[3] - below[3]) <= 1e-9 * 2 * args["f22"]
    assert flange_force(0.0101, 1.46e7, 9.1e-3) == pytest.approx((-1.46e7 * 1e-3, -1.46e7))
    assert flange_force(-0.0101, 1.46e7, 9.1e-3) == pytest.approx((1.46e7 * 1e-3, -1.46e7))
    assert flange_force(0.009, 1.46e7, 9.1e-3) == (0.0, 0.0)


def test_the_ramp_at_zero_deceleration_is_the_constant_speed_run(cooperrider):
    model = build_model(cooperrider, "bogie", kinematics="exact")
    start = np.zeros(12)
    start[0] = 5e-3
    t = np.linspace(0.0, 0.5, 51)
    steady = model.simulate(start, t, 60.0)
    ramp = model.simulate_ramp(start, t, 60.0, 0.0)
    np.testing.assert_array_equal(ramp.y, steady.y)
    slowing = model.simulate_ramp(start, t, 60.0, 20.0)
    assert not np.array_equal(slowing.y[-1], steady.y[-1])
    with pytest.raises(ValueError, match="^speed: "):
        model.simulate_ramp(start, np.linspace(0.0, 10.0, 3), 60.0, 10.0)  # would reach -40 m/s


def test_bad_input_is_refused_by_name(cooperrider):
    with pytest.raises(ValueError, match="^lateral: the bogie model needs a \\[lateral\\] section"):
        build_model(load_preset("paper"), "bogie")
    with pytest.raises(ValueError, match="^lateral: the half model has no lateral dynamics"):
        build_model(cooperrider, "half")
    model = build_model(cooperrider, "wheelset")
    with pytest.raises(ValueError, match="^speed: "):
        model.simulate(np.zeros(4), np.array([0.0, 1.0]), 250.0)
    assert model.vector_field(np.zeros(4), 199.0).shape == (4,)  # lateral kinds run to 200 m/s
    with pytest.raises(ValueError, match="^solver.method: the reference's lateral kinds support rk4 or rk4-stepped"):
        build_model(cooperrider, "bogie", solver=SolverSettings(method="dop853"))
    with pytest.raises(ValueError, match=r"^lateral\.wheel_load_n: expected a positive number"):
        cooperrider.replace({"lateral.wheel_load_n": -1.0})
