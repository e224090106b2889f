"""The one layout per model kind (wagon/layout.py) and the forcing as an object (wagon/track.py)."""

import math

import numpy as np
import pytest
from toy_models import ForcedOscillator

import mbs_models.exudyn
import reference_ode
from comparison.dynamics.orbits import shoot_orbit
from comparison.dynamics.signals import compute_signals
from mbs_models.exudyn.planar import check_planar
from reference_ode.matrices import topology_of
from wagon import layout as wl
from wagon.model import MODEL_KINDS, contact_names, dof_names, n_wheels, state_names
from wagon.parameters import load_preset, preset_names
from wagon.track import (
    AperiodicForcingError,
    CosineRail,
    CosineTrack,
    RandomTrack,
    require_period,
    wagon_track,
)

PAPER = load_preset("paper")
SPEED = 100 / 3.6  # m/s

#: docs/model.md §1.3, typed from the table (not from the code).
DOC_NAMES = {
    "quarter": ("carbody_z", "carbody_pitch", "bogie_z", "bogie_pitch", "wheelset1_z", "wheelset2_z"),
    "half": (
        "carbody_z", "carbody_pitch", "bogie1_z", "bogie1_pitch", "bogie2_z", "bogie2_pitch",
        "wheelset1_z", "wheelset2_z", "wheelset3_z", "wheelset4_z",
    ),
}
DOC_WHEELS = {"quarter": 2, "half": 4}


@pytest.mark.parametrize("kind", ["quarter", "half"])
def test_names_and_counts_derive_from_the_layout_as_docs_model_1_3(kind):
    lay = wl.layout(PAPER, kind)
    assert dof_names(kind) == lay.dof_names == DOC_NAMES[kind]
    assert lay.n_dof == len(DOC_NAMES[kind])
    assert n_wheels(kind) == lay.n_wheels == DOC_WHEELS[kind]
    assert contact_names(kind) == tuple(f"contact{i}" for i in range(1, DOC_WHEELS[kind] + 1))
    assert state_names(kind)[lay.n_dof :] == tuple(f"{n}_dot" for n in DOC_NAMES[kind])
    assert MODEL_KINDS == ("quarter", "half", "full", "wheelset", "bogie")


def test_names_do_not_depend_on_parameter_values():
    """Every preset builds every kind of its family (vertical without ``[lateral]``, lateral with it) with the same
    names, and the other family's kinds refuse it by naming the section."""
    for name in preset_names():
        p = load_preset(name)
        for kind in MODEL_KINDS:
            if (kind in wl.LATERAL_KINDS) != (p.lateral is not None):
                with pytest.raises(ValueError, match=r"^lateral: "):
                    wl.layout(p, kind)
                continue
            lay = wl.layout(p, kind)
            assert (lay.dof_names, lay.contact_names) == (dof_names(kind), contact_names(kind)), (name, kind)


def test_a_new_kind_is_one_registry_entry(monkeypatch):
    """A throwaway kind (one bogie on one wheelset, no car body) registered by one entry: names derive."""

    def unicycle(params):
        bogie = wl.LayoutBody("bogie", "bogie", ("z", "pitch"), 0.0, params.bogie.mass_kg,
                              params.bogie.pitch_inertia_kg_m2)
        wheel = wl.LayoutBody("wheelset1", "wheelset", ("z",), 0.0, params.wheelset.mass_kg)
        sus = wl.Suspension("primary", wl.Point("bogie", 0.0), wl.Point("wheelset1", 0.0), 1.0, 0.0)
        contact = wl.Contact("contact1", "wheelset1", wl.Point("wheelset1", 0.0), "vertical", 0.0)
        return wl.Layout("unicycle", (bogie, wheel), (sus,), (contact,))

    with pytest.raises(ValueError, match="model"):
        dof_names("unicycle")
    monkeypatch.setitem(wl.LAYOUT_BUILDERS, "unicycle", unicycle)
    assert dof_names("unicycle") == ("bogie_z", "bogie_pitch", "wheelset1_z")
    assert contact_names("unicycle") == ("contact1",) and n_wheels("unicycle") == 1
    # the reference engine builds it from the layout alone: M is the bodies' masses and inertia
    topo = reference_ode.matrices.topology(PAPER, "unicycle")
    mats = reference_ode.matrices.assemble_topology(topo, PAPER.environment.gravity_m_per_s2)
    np.testing.assert_array_equal(
        np.diag(mats.M), [PAPER.bogie.mass_kg, PAPER.bogie.pitch_inertia_kg_m2, PAPER.wheelset.mass_kg]
    )


def _full_like_layout(params):
    """The 3D wagon's data for one bogie (design: roll, lateral points, left/right contacts at half load)."""
    b_p, b_0 = 1.0, 0.75
    bogie = wl.LayoutBody("bogie1", "bogie", ("z", "pitch", "roll"), -4.1, 1575.0, 257.0, roll_inertia_kg_m2=1.0e3)
    wheel = wl.LayoutBody("wheelset1", "wheelset", ("z", "roll"), -5.0, 1100.0, roll_inertia_kg_m2=600.0)
    sus = tuple(
        wl.Suspension(f"primary_wheelset1_{side}", wl.Point("bogie1", -0.9, y), wl.Point("wheelset1", 0.0, y), 1.25e7,
                      2.18e4)
        for side, y in (("left", b_p), ("right", -b_p))
    )
    contacts = tuple(
        wl.Contact(f"contact1_{side}", "wheelset1", wl.Point("wheelset1", 0.0, y), side, 0.0, hertz_scale=0.5)
        for side, y in (("left", b_0), ("right", -b_0))
    )
    return wl.Layout("full-part", (bogie, wheel), sus, contacts)


def test_the_full_wagon_fits_the_data_types_and_the_engines_refuse_it():
    lay = _full_like_layout(PAPER)
    assert lay.dof_names == ("bogie1_z", "bogie1_pitch", "bogie1_roll", "wheelset1_z", "wheelset1_roll")
    assert lay.contact_names == ("contact1_left", "contact1_right")
    assert lay.dof_index("wheelset1", "roll") == 4 and lay.dof_index("wheelset1", "pitch") == -1
    with pytest.raises(ValueError, match="reference engine"):
        topology_of(lay)
    track = wagon_track(PAPER, lay)
    assert track.wheel_rails == ("left", "right")
    with pytest.raises(ValueError, match="Exudyn"):
        check_planar(lay, track)
    assert "full" in MODEL_KINDS  # its layout is registered; each engine lists it once its equations build it


def test_layout_validation_names_the_fault():
    body = wl.LayoutBody("bogie", "bogie", ("z", "pitch"), 0.0, 1.0, 1.0)
    with pytest.raises(ValueError, match="coordinates expected distinct"):
        wl.LayoutBody("x", "bogie", ("z", "z"), 0.0, 1.0)
    with pytest.raises(ValueError, match="coordinates expected distinct"):
        wl.LayoutBody("x", "bogie", ("z", "heave"), 0.0, 1.0)
    with pytest.raises(ValueError, match="yaw_inertia_kg_m2 expected > 0 for a body with a yaw"):
        wl.LayoutBody("x", "wheelset", ("y", "yaw"), 0.0, 1.0)
    with pytest.raises(ValueError, match="direction expected one of"):
        wl.Suspension("s", wl.Point("bogie", 0.0), wl.Point(None, 0.0), 1.0, 0.0, direction="sideways")
    with pytest.raises(ValueError, match="tangential_law expected one of"):
        wl.Contact("contact1", "w", wl.Point("w", 0.0), "vertical", 0.0, tangential_law="kalker")
    with pytest.raises(ValueError, match="pitch_inertia"):
        wl.LayoutBody("x", "bogie", ("z", "pitch"), 0.0, 1.0, 0.0)
    with pytest.raises(ValueError, match="on a wheelset"):
        wl.Layout("k", (body,), (), (wl.Contact("contact1", "bogie", wl.Point("bogie", 0.0), "vertical", 0.0),))
    with pytest.raises(ValueError, match="unknown body"):
        wl.Layout("k", (body,), (wl.Suspension("s", wl.Point("bogie", 0.0), wl.Point("nobody", 0.0), 1.0, 0.0),), ())


def test_cosine_track_period_start_and_wheel_delays():
    lay = wl.layout(PAPER, "half")
    track = wagon_track(PAPER, lay)
    d, a = PAPER.track.irregularity_wavelength_m, PAPER.track.irregularity_depth_m
    assert track.period(SPEED) == d / SPEED  # the same expression as before: bit for bit
    assert track.periodic_from_s(SPEED) == pytest.approx(10.0 / SPEED, rel=1e-14)  # 2l + 2L = 10 m
    t = 0.31
    expected = [0.5 * a * (1 - math.cos(2 * math.pi * (SPEED * t - s) / d)) if SPEED * t >= s else 0.0
                for s in (0.0, 1.8, 8.2, 10.0)]
    np.testing.assert_allclose(track.wheel_eta(t, SPEED), expected, rtol=1e-12, atol=1e-18)
    assert wagon_track(load_preset("paper-no-delay"), lay).wheel_offsets_m == (0.0,) * 4
    with pytest.raises(ValueError, match="speed"):
        track.period(0.0)


def test_a_right_rail_is_possible():
    left = CosineRail(0.0112, 10.8)
    right = CosineRail(0.0112, 10.8, start_m=5.4)  # antiphase: the right dip starts half a wavelength later
    track = CosineTrack(left, right, (0.0, 1.8), ("left", "right"))
    x = np.array([-1.0, 2.0, 5.4, 8.0])
    np.testing.assert_array_equal(track.eta(x, "right"), right.eta(x))
    assert track.eta(2.0, "right") == 0.0 and track.eta(2.0, "left") > 0.0
    np.testing.assert_allclose(track.eta(x, "vertical"), 0.5 * (left.eta(x) + right.eta(x)), rtol=1e-15)
    assert track.period(SPEED) == 10.8 / SPEED
    # the second wheel runs on the right rail, which starts at 5.4 m: periodic from (1.8 + 5.4) / V
    assert track.periodic_from_s(SPEED) == pytest.approx(7.2 / SPEED, rel=1e-14)
    t = 0.4
    np.testing.assert_allclose(track.wheel_eta(t, SPEED), [left.eta(SPEED * t), right.eta(SPEED * t - 1.8)])
    with pytest.raises(ValueError, match="rails differ"):
        track.centre_line()
    # rails of two wavelengths: quasi-periodic, no period
    assert CosineTrack(left, CosineRail(0.01, 7.0), (0.0,), ("vertical",)).period(SPEED) is None


def test_random_track_has_no_period():
    p = PAPER.replace({"track.kind": "random", "track.spectrum": "fra-5"})
    track = wagon_track(p, wl.layout(p, "quarter"))
    assert isinstance(track, RandomTrack)
    assert track.period(SPEED) is None and track.periodic_from_s(SPEED) is None
    assert track.wheel_eta(-1.0, SPEED).tolist() == [0.0, 0.0]  # flat before x = 0
    with pytest.raises(AperiodicForcingError, match="random"):
        require_period(track, SPEED)


@pytest.mark.parametrize("engine", ["reference", "exudyn"])
def test_both_engines_carry_the_track_and_layout(engine):
    build = reference_ode.build_model if engine == "reference" else mbs_models.exudyn.build_model
    m = build(PAPER, "half")
    assert m.layout == wl.layout(PAPER, "half")
    assert m.track == wagon_track(PAPER, m.layout)
    assert m.state_names == state_names("half") and m.n_wheels == 4


def test_periodic_analyses_refuse_a_forcing_without_period():
    toy = ForcedOscillator(force_amplitude=1.0, periodic=False)
    with pytest.raises(AperiodicForcingError, match="no period"):
        shoot_orbit(toy, 1.0, np.zeros(2))
    with pytest.raises(ValueError, match="toy track"):
        compute_signals(toy, 1.0, n_periods=2, samples_per_period=8, transient_periods=0)


def _lateral_layout(coordinates=("y", "yaw")) -> wl.Layout:
    """A wheelset in ``coordinates`` on lateral springs to the ground: coordinates no wagon kind has."""
    ws = wl.LayoutBody("wheelset1", "wheelset", coordinates, 0.0, 1000.0,
                       pitch_inertia_kg_m2=500.0 if "pitch" in coordinates else 0.0,
                       yaw_inertia_kg_m2=500.0 if "yaw" in coordinates else 0.0)
    springs = tuple(wl.Suspension(f"lateral_{i}", wl.Point("wheelset1", s), wl.Point(None, s), 1.0e6, 1.0e3,
                                  direction="lateral") for i, s in enumerate((-1.0, 1.0)))
    return wl.Layout("lateral-toy", (ws,), springs, ())


def test_the_vocabulary_takes_any_rigid_body_coordinates_and_the_engines_refuse_what_they_do_not_build():
    lay = _lateral_layout()
    assert lay.dof_names == ("wheelset1_y", "wheelset1_yaw")
    assert [wl.is_rotation(wl.coordinate_of(n)) for n in (*lay.dof_names, "wheelset1_yaw_dot")] == [False, True, True]
    # lateral displacement and yaw on lateral springs: the horizontal plane, which the planar engines build
    assert lay.plane.name == "horizontal" and not lay.plane.gravity
    assert topology_of(lay).weighted is False and not lay.weighted
    assert wl.layout(PAPER, "quarter").weighted and wl.layout(PAPER, "full").weighted  # the vertical plane, 3D
    mixed = _lateral_layout(("y", "pitch"))  # a translation of one plane, a rotation of the other
    assert mixed.plane is None and not mixed.is_planar
    with pytest.raises(ValueError, match=r"the reference engine \(planar equations\) is planar; .* lies in no "
                                         r"plane of \('vertical', 'horizontal'\)"):
        topology_of(mixed)
    with pytest.raises(ValueError, match=r"the reference engine \(3D equations\) supports bodies in .* wheelset1 "
                                         r"has \('y', 'yaw'\)"):
        from reference_ode.full import topology_of as full_topology_of

        full_topology_of(lay)
    with pytest.raises(ValueError, match="the Exudyn planar wagon is planar"):
        check_planar(mixed, wagon_track(PAPER, wl.layout(PAPER, "quarter")))
    # the wagon kinds: planar exactly where the engines build them in the plane
    assert wl.layout(PAPER, "quarter").plane.name == "vertical" and wl.layout(PAPER, "half").is_planar
    assert not wl.layout(PAPER, "full").is_planar


def test_a_layout_names_its_readings():
    seen = wl.layout(PAPER, "half").observables
    assert (seen.floor_bounce, seen.floor_pitch, seen.bogie_bounce) == ("carbody_z", "carbody_pitch", "bogie1_z")
    assert wl.layout(PAPER, "quarter").observables.bogie_bounce == "bogie_z"
    with pytest.raises(ValueError, match="wagon readings need a car body"):
        _ = _lateral_layout().observables
