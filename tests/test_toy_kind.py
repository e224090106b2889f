"""A model kind with coordinates no wagon kind has, built by both engines from its layout alone.

The kind is one layout builder: a bogie frame in lateral displacement ``y`` and yaw in the horizontal plane, held
by two lateral spring-dampers to the ground at ``s = -L`` and ``s = +L`` (the primary suspension's data). Nothing
else is written for it: the reference's planar equations and Exudyn's planar system build it as they build the
wagon in the vertical plane (wagon.layout.Plane), and it passes the rules every model passes
(tests/test_conformance.py), its modes are the closed form, and the two engines' free vibrations agree.

The kind is registered for this module only: one ``LAYOUT_BUILDERS`` entry, and each engine's registry entry
listing it.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import wagon.layout as wl
from comparison.pipeline import registry
from comparison.pipeline.registry import build_model
from tests import test_conformance as conformance
from wagon.parameters import WagonParameters, load_preset

KIND = "lateral-toy"
PARAMS = load_preset("paper")


def lateral_toy_layout(params: WagonParameters) -> wl.Layout:
    """A bogie frame in ``(y, yaw)`` on two lateral spring-dampers to ground at ``s = -L, +L``."""
    bg, k, c, L = params.bogie, params.primary.stiffness_n_per_m, params.primary.damping_n_s_per_m, \
        params.primary_lever_arm_m
    frame = wl.LayoutBody("bogie", "bogie", ("y", "yaw"), 0.0, bg.mass_kg, yaw_inertia_kg_m2=bg.yaw_inertia_kg_m2)
    springs = tuple(wl.Suspension(f"lateral_{side}", wl.Point("bogie", s), wl.Point(None, s), k, c,
                                  direction="lateral") for side, s in (("front", -L), ("rear", L)))
    return wl.Layout(KIND, (frame,), springs, ())


@pytest.fixture(scope="module", autouse=True)
def toy_kind():
    """The kind registered: its layout builder, and in each engine's list of kinds."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setitem(wl.LAYOUT_BUILDERS, KIND, lateral_toy_layout)
        kinds = (*registry.MODEL_KINDS, KIND)
        mp.setattr(registry, "MODEL_KINDS", kinds)
        for name, spec in list(registry.ENGINES.items()):
            mp.setitem(registry.ENGINES, name, dataclasses.replace(spec, models=(*spec.models, KIND)))
        yield


CASES = [(e, k) for e in ("reference", "exudyn") for k in registry.ENGINES[e].kinematics]


@pytest.fixture(scope="module", params=CASES, ids=lambda c: "-".join(c))
def case(request, toy_kind):
    engine, kinematics = request.param
    return build_model(engine, PARAMS, KIND, kinematics=kinematics)


#: The conformance rules that take one model (tests/test_conformance.py), each run on the toy kind.
RULES = (
    conformance.test_rule_1_names_and_shapes,
    conformance.test_rule_2_static_equilibrium,
    conformance.test_rule_3_linear_modes_sorted,
    conformance.test_rule_4_simulate_hits_t_eval_and_is_pure,
    conformance.test_rule_4_flat_track_keeps_static_state,
    conformance.test_rule_5_failure_is_a_status,
    conformance.test_rule_6_flow_rows_are_independent_and_match_simulate,
    conformance.test_rule_7_invalid_speed_raises_before_integrating,
    conformance.test_accelerations_are_the_derivative_of_the_sampled_velocities,
    conformance.test_accelerations_of_a_failed_run_match_its_samples,
)


@pytest.mark.parametrize("rule", RULES, ids=lambda r: r.__name__.removeprefix("test_"))
def test_the_toy_kind_passes_the_conformance_rules(case, rule):
    rule(case)


def test_the_toy_kind_has_the_coordinates_no_wagon_kind_has(case):
    assert case.state_names[: case.n_dof] == ("bogie_y", "bogie_yaw")
    assert case.n_wheels == 0 and case.layout.plane.name == "horizontal"


def test_its_modes_are_the_closed_form(case):
    """Lateral bounce ``w = sqrt(2 k / m)`` and yaw ``w = L sqrt(2 k / I)``, damping ``zeta = C / (2 sqrt(K M))``
    (``frequencies_hz`` is ``|lambda| / 2 pi``, the undamped natural frequency)."""
    bg, k, c, L = PARAMS.bogie, PARAMS.primary.stiffness_n_per_m, PARAMS.primary.damping_n_s_per_m, \
        PARAMS.primary_lever_arm_m
    modes = []
    for mass, stiffness, damping in ((bg.mass_kg, 2 * k, 2 * c), (bg.yaw_inertia_kg_m2, 2 * k * L**2, 2 * c * L**2)):
        w = math.sqrt(stiffness / mass)
        zeta = damping / (2.0 * math.sqrt(stiffness * mass))
        modes.append((w / (2.0 * math.pi), zeta))
    modes.sort()
    got = case.linear_modes()
    # Exudyn linearises by numerical differentiation of its residual (~1e-7 relative)
    rtol = 1e-12 if case.engine == "reference" else 1e-6
    np.testing.assert_allclose(got.frequencies_hz, [f for f, _ in modes], rtol=rtol)
    np.testing.assert_allclose(got.damping_ratios, [z for _, z in modes], rtol=rtol)


def test_the_engines_agree_on_its_free_vibration(toy_kind):
    """Exudyn against the reference's exact kinematics from the same kick: the engine error, at the engine tolerance."""
    ref = build_model("reference", PARAMS, KIND, kinematics="exact")
    exu = build_model("exudyn", PARAMS, KIND, kinematics="exact")
    y0 = np.array([0.0, 0.0, 0.05, 0.02])  # m/s, rad/s: a yaw of about 3 mrad
    t = np.linspace(0.0, 1.0, 101)
    a, b = (m.simulate(y0, t, 1.0) for m in (exu, ref))
    assert a.status.ok and b.status.ok
    scale = np.ptp(b.y[:, :2], axis=0)
    assert np.all(scale > 0.0)
    error = np.max(np.abs(a.y[:, :2] - b.y[:, :2]) / scale)
    assert error <= registry.ENGINES["exudyn"].tolerances.time_history, error
    # the exact kinematics differ from the small angle one at this yaw: the motion is not the linear one
    paper = build_model("reference", PARAMS, KIND, kinematics="paper").simulate(y0, t, 1.0)
    assert np.max(np.abs(paper.y[:, :2] - b.y[:, :2]) / scale) > 100 * error
