"""The wagon's force elements in MuJoCo: one passive-force callback, evaluated at every Runge-Kutta stage.

MuJoCo's RK4 (``mj_RungeKutta``) evaluates the whole forward pipeline at each of its four stages, with ``d.time``
at the stage's time, and calls the global passive-force callback ``mjcb_passive`` inside it; a force written into
``qfrc_applied`` or ``xfrc_applied`` from outside the step would be held over the step instead. So every force
that is not MuJoCo's own (gravity, the rigid bodies' inertia) is computed here, per stage:

- each suspension of the layout: a linear spring-damper along the vertical between two body points (or a body
  point and the ground), compression ``Δ = u_upper - u_lower`` of the points' downward displacements and its rate
  (docs/model.md §3.1, §5);
- each wheel-rail contact: Hertz's law ``F = c (δ/G)^{3/2}`` for ``δ > 0``, else 0, ``δ`` the contact point's
  downward displacement minus the rail's dip under it (docs/model.md §3.2), the dip of the cosine rail or the
  stored random profile's linear interpolant (§3.3).

The laws are written here from docs/model.md, not imported from the other engines, so that MuJoCo's vote is
independent of theirs (tests/test_mujoco.py checks them against ``wagon.contact`` and ``wagon.track``). The
kinematics are MuJoCo's: each point's position is its site's ``site_xpos`` and its velocity the body's spatial
velocity ``cvel`` moved to the point, and each force enters as a body wrench in ``xfrc_applied``, which MuJoCo maps
to generalized forces with its own Jacobians in the same stage.

The callback is a numba ``cfunc`` (a C function pointer, which MuJoCo calls without Python), compiled once and
cached. It reads its element tables from ``d.userdata`` (written by :func:`pack`), so one compiled function
serves every model kind and every copy. It reaches ``d``'s arrays through their pointers in the ``mjData``
struct, whose word offsets are those of the pinned MuJoCo (:data:`MJDATA_WORDS`); :func:`check_mjdata_layout`
verifies them on the installed library before the first use and refuses a library whose layout differs.
"""

from __future__ import annotations

import ctypes
import functools
import math
from dataclasses import dataclass

import mujoco
import numpy as np
from numba import carray, cfunc, njit, types
from numba.core import cgutils
from numba.extending import intrinsic

#: Word (8-byte) offsets of the ``mjData`` fields the callback reads, for MuJoCo 4.2.0: ``time`` from the struct's
#: start, the array pointers from ``time``. Found by :func:`mjdata_word_offsets` on probe models in which every
#: neighbouring array has a size of its own (arrays of size 0 share their neighbour's address).
MJDATA_WORDS: dict[str, int] = {
    "time": 20082,
    "xfrc_applied": 14,
    "userdata": 20,
    "xipos": 28,
    "site_xpos": 36,
    "subtree_com": 43,
    "cvel": 84,
}
TIME_WORD = MJDATA_WORDS["time"]
XFRC_WORD = TIME_WORD + MJDATA_WORDS["xfrc_applied"]
USERDATA_WORD = TIME_WORD + MJDATA_WORDS["userdata"]
XIPOS_WORD = TIME_WORD + MJDATA_WORDS["xipos"]
SITE_XPOS_WORD = TIME_WORD + MJDATA_WORDS["site_xpos"]
SUBTREE_COM_WORD = TIME_WORD + MJDATA_WORDS["subtree_com"]
CVEL_WORD = TIME_WORD + MJDATA_WORDS["cvel"]
#: Words of ``mjData`` the callback views (enough to hold every pointer above).
MJDATA_SPAN = CVEL_WORD + 1

#: ``d.userdata[0]`` of a wagon's data: the callback leaves any other MuJoCo model in the process alone.
MAGIC = 7.31e13

# userdata header slots
H_MAGIC, H_SIZE, H_NBODY, H_NSITE, H_NSPRING, H_NCONTACT, H_SPEED, H_FLAT, H_HERTZ_G, H_DX = range(10)
H_SPRINGS, H_CONTACTS, H_FORCES = 10, 11, 12
HEADER = 13
SPRING_COLUMNS = 6  # upper site, upper body, lower site, lower body (0: the world), k [N/m], c [N s/m]
CONTACT_COLUMNS = 9  # site, body, Hertz scale, offset s_i [m], rail kind, start [m], depth [m], wavelength [m],
#                      or for a profile: first userdata index of its table, number of points
RAIL_COSINE, RAIL_PROFILE = 0.0, 1.0


@dataclass(frozen=True)
class SpringRow:
    """One vertical spring-damper: MuJoCo site and body ids of its two points (lower body 0: the ground)."""

    upper_site: int
    upper_body: int
    lower_site: int
    lower_body: int
    stiffness_n_per_m: float
    damping_n_s_per_m: float


@dataclass(frozen=True)
class ContactRow:
    """One Hertz contact at a wheel's site, and the rail under it (a cosine rail or a sampled profile)."""

    site: int
    body: int
    hertz_scale: float
    offset_m: float
    rail_start_m: float = 0.0
    rail_depth_m: float = 0.0
    rail_wavelength_m: float = 1.0
    profile_m: np.ndarray | None = None


def pack(n_body: int, n_site: int, hertz_g: float, dx_m: float, springs: tuple[SpringRow, ...],
         contacts: tuple[ContactRow, ...]) -> np.ndarray:
    """The ``d.userdata`` of a wagon: header, spring rows, contact rows, contact-force outputs, profile tables.

    The speed and the flat-track flag are set per solve (:func:`set_speed`, :func:`set_flat`).
    """
    profiles = [c.profile_m for c in contacts if c.profile_m is not None]
    springs_at = HEADER
    contacts_at = springs_at + SPRING_COLUMNS * len(springs)
    forces_at = contacts_at + CONTACT_COLUMNS * len(contacts)
    tables_at = forces_at + len(contacts)
    size = tables_at + sum(p.size for p in profiles)
    ud = np.zeros(size)
    ud[H_MAGIC], ud[H_SIZE], ud[H_NBODY], ud[H_NSITE] = MAGIC, size, n_body, n_site
    ud[H_NSPRING], ud[H_NCONTACT], ud[H_SPEED], ud[H_FLAT] = len(springs), len(contacts), 1.0, 1.0
    ud[H_HERTZ_G], ud[H_DX] = hertz_g, dx_m
    ud[H_SPRINGS], ud[H_CONTACTS], ud[H_FORCES] = springs_at, contacts_at, forces_at
    for j, s in enumerate(springs):
        ud[springs_at + SPRING_COLUMNS * j: springs_at + SPRING_COLUMNS * (j + 1)] = (
            s.upper_site, s.upper_body, s.lower_site, s.lower_body, s.stiffness_n_per_m, s.damping_n_s_per_m)
    table = tables_at
    for i, c in enumerate(contacts):
        row = contacts_at + CONTACT_COLUMNS * i
        ud[row: row + 4] = c.site, c.body, c.hertz_scale, c.offset_m
        if c.profile_m is None:
            ud[row + 4: row + 8] = RAIL_COSINE, c.rail_start_m, c.rail_depth_m, c.rail_wavelength_m
        else:
            ud[row + 4: row + 7] = RAIL_PROFILE, table, c.profile_m.size
            ud[table: table + c.profile_m.size] = c.profile_m
            table += c.profile_m.size
    return ud


def set_speed(userdata: np.ndarray, speed_m_s: float, flat_track: bool) -> None:
    """Write the run's speed [m/s] and whether the track is flat (statics, modes) into a wagon's userdata."""
    userdata[H_SPEED] = speed_m_s
    userdata[H_FLAT] = 1.0 if flat_track else 0.0


def contact_forces(userdata: np.ndarray) -> np.ndarray:
    """The wheel-rail forces [N] of the callback's last evaluation (after ``mj_forward``: of that state)."""
    at, n = int(userdata[H_FORCES]), int(userdata[H_NCONTACT])
    return userdata[at: at + n].copy()


@njit(cache=True)
def rail_dip(ud: np.ndarray, row: int, x_m: float) -> float:
    """The rail's dip [m] (positive down) under a wheel at ``x`` along the track: 0 before the section."""
    if ud[row + 4] == RAIL_COSINE:
        u = x_m - ud[row + 5]
        if u < 0.0:
            return 0.0
        return 0.5 * ud[row + 6] * (1.0 - math.cos(2.0 * math.pi * u / ud[row + 7]))
    if x_m < 0.0:
        return 0.0
    first, n = int(ud[row + 5]), int(ud[row + 6])
    u = x_m / ud[H_DX]
    last = n - 1
    if u > last:
        return math.nan  # past the profile's end: the engine checks a run's reach before it starts
    j = min(int(math.floor(u)), last - 1)
    return ud[first + j] + (u - j) * (ud[first + j + 1] - ud[first + j])


@njit(cache=True)
def hertz(delta_m: float, scale: float, g: float) -> float:
    """Hertz's normal force [N], ``scale (δ/G)^{3/2}`` in contact and 0 once it opens (docs/model.md §3.2)."""
    if delta_m <= 0.0:
        return 0.0
    return scale * (delta_m / g) ** 1.5


@njit(cache=True)
def _point(site_xpos, subtree_com, cvel, site: int, body: int) -> tuple[float, float]:
    """Downward position and velocity [m, m/s] of a site: ``v = v_c + ω × (p - c)`` at the body's subtree centre."""
    pz = site_xpos[3 * site + 2]
    if body == 0:
        return pz, 0.0
    rx = site_xpos[3 * site] - subtree_com[3 * body]
    ry = site_xpos[3 * site + 1] - subtree_com[3 * body + 1]
    wx, wy = cvel[6 * body], cvel[6 * body + 1]
    return pz, cvel[6 * body + 5] + wx * ry - wy * rx


@njit(cache=True)
def _push(xfrc, xipos, site_xpos, site: int, body: int, fz: float) -> None:
    """Add a vertical force ``fz`` [N] at a site to its body's wrench at the centre of mass (``xfrc_applied``)."""
    if body == 0:
        return
    rx = site_xpos[3 * site] - xipos[3 * body]
    ry = site_xpos[3 * site + 1] - xipos[3 * body + 1]
    xfrc[6 * body + 2] += fz
    xfrc[6 * body + 3] += ry * fz  # (r × f)_x with f = (0, 0, fz)
    xfrc[6 * body + 4] -= rx * fz


@njit(cache=True)
def evaluate(ud, t, site_xpos, subtree_com, xipos, cvel, xfrc) -> None:
    """Every force element of a wagon at time ``t`` [s] into ``xfrc`` (shape (nbody*6,), overwritten)."""
    xfrc[:] = 0.0
    at = int(ud[H_SPRINGS])
    for j in range(int(ud[H_NSPRING])):
        row = at + SPRING_COLUMNS * j
        su, bu, sl, bl = int(ud[row]), int(ud[row + 1]), int(ud[row + 2]), int(ud[row + 3])
        zu, vu = _point(site_xpos, subtree_com, cvel, su, bu)
        zl, vl = _point(site_xpos, subtree_com, cvel, sl, bl)
        force = ud[row + 4] * (zu - zl) + ud[row + 5] * (vu - vl)  # compression pushes the upper point up
        _push(xfrc, xipos, site_xpos, su, bu, -force)
        _push(xfrc, xipos, site_xpos, sl, bl, force)
    at, out = int(ud[H_CONTACTS]), int(ud[H_FORCES])
    speed, flat, g = ud[H_SPEED], ud[H_FLAT] != 0.0, ud[H_HERTZ_G]
    for i in range(int(ud[H_NCONTACT])):
        row = at + CONTACT_COLUMNS * i
        site, body = int(ud[row]), int(ud[row + 1])
        z, _ = _point(site_xpos, subtree_com, cvel, site, body)
        dip = 0.0 if flat else rail_dip(ud, row, speed * t - ud[row + 3])
        force = hertz(z - dip, ud[row + 2], g)
        ud[out + i] = force
        _push(xfrc, xipos, site_xpos, site, body, -force)


@intrinsic
def _address_as_pointer(typingctx, address):
    """An integer address as a ``void*`` (what ``numba.carray`` views)."""
    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], cgutils.voidptr_t)

    return types.voidptr(address), codegen


@cfunc(types.void(types.voidptr, types.voidptr), cache=True, nopython=True)
def passive_callback(m, d):  # pragma: no cover - called by MuJoCo, not by Python
    words = carray(d, (MJDATA_SPAN,), np.int64)
    if words[USERDATA_WORD] == 0:
        return
    head = carray(_address_as_pointer(words[USERDATA_WORD]), (HEADER,), np.float64)
    if head[H_MAGIC] != MAGIC:
        return  # not a wagon's data
    ud = carray(_address_as_pointer(words[USERDATA_WORD]), (int(head[H_SIZE]),), np.float64)
    nbody, nsite = int(head[H_NBODY]), int(head[H_NSITE])
    t = carray(d, (MJDATA_SPAN,), np.float64)[TIME_WORD]
    evaluate(
        ud, t,
        carray(_address_as_pointer(words[SITE_XPOS_WORD]), (3 * nsite,), np.float64),
        carray(_address_as_pointer(words[SUBTREE_COM_WORD]), (3 * nbody,), np.float64),
        carray(_address_as_pointer(words[XIPOS_WORD]), (3 * nbody,), np.float64),
        carray(_address_as_pointer(words[CVEL_WORD]), (6 * nbody,), np.float64),
        carray(_address_as_pointer(words[XFRC_WORD]), (6 * nbody,), np.float64),
    )


def python_callback(m: mujoco.MjModel, d: mujoco.MjData) -> None:
    """The same callback in plain Python (``evaluate``'s Python source on MuJoCo's arrays): the slow reference route.

    Installed instead of the compiled one by ``callback="python"`` to measure what compiling saves.
    """
    ud = d.userdata
    if ud.size < HEADER or ud[H_MAGIC] != MAGIC:
        return
    evaluate.py_func(ud, d.time, d.site_xpos.reshape(-1), d.subtree_com.reshape(-1), d.xipos.reshape(-1),
                     d.cvel.reshape(-1), d.xfrc_applied.reshape(-1))


CALLBACKS = ("compiled", "python")


def install(callback: str) -> None:
    """Make ``callback`` MuJoCo's passive-force callback in this process (a global of the library).

    The wagon's callback stays installed: it acts only on data whose userdata starts with :data:`MAGIC`, so any
    other MuJoCo model of the process runs as without it.
    """
    if callback not in CALLBACKS:
        raise ValueError(f"callback: expected one of {', '.join(CALLBACKS)}, got {callback!r}")
    check_mjdata_layout()
    mujoco.set_mjcb_passive(passive_callback.ctypes if callback == "compiled" else python_callback)


def compile_xml(xml: str) -> mujoco.MjModel:
    """MuJoCo's model of the MJCF ``xml``, compiled with the compiled callback installed.

    Compiling runs MuJoCo's pipeline (``mj_setConst``), and the Python bindings cannot call a Python callback for
    a model they do not own yet (it fails with "Python exception raised"); the compiled callback leaves the
    compiler's data alone (no wagon tables in it yet).
    """
    install("compiled")
    return mujoco.MjModel.from_xml_string(xml)


_PROBE_XML = """<mujoco><size nuserdata="5"/><worldbody><light pos="0 0 3"/><camera pos="0 0 3"/>
<body mocap="true"><geom size=".1"/></body>
<body><joint name="j" type="slide"/><geom size=".1"/><site name="s"/><site/><camera pos="0 0 1"/>
<light pos="0 0 1"/><inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/></body></worldbody>
<actuator><general joint="j" dyntype="integrator" gainprm="1"/></actuator>
<sensor><framepos objtype="site" objname="s"/></sensor></mujoco>"""
_TIME_SENTINEL = 1.234567e-200


def mjdata_word_offsets() -> dict[str, int]:
    """The offsets of :data:`MJDATA_WORDS` as found on the installed MuJoCo; ``RuntimeError`` when ambiguous.

    A probe ``mjData`` whose every array has a size: ``time`` is the one word holding a sentinel written into
    it, and each array's pointer the one word after it holding the array's address.
    """
    m = mujoco.MjModel.from_xml_string(_PROBE_XML)
    d = mujoco.MjData(m)
    d.time = _TIME_SENTINEL
    raw = ctypes.string_at(d._address, 8 * (TIME_WORD + 400))
    doubles, words = np.frombuffer(raw, np.float64), np.frombuffer(raw, np.int64)
    times = np.flatnonzero(doubles == _TIME_SENTINEL)
    if times.size != 1:
        raise RuntimeError(f"mujoco {mujoco.__version__}: mjData.time not found once in the struct ({times.size}x)")
    t = int(times[0])
    found = {"time": t}
    for name in MJDATA_WORDS:
        if name == "time":
            continue
        hits = np.flatnonzero(words[t:] == getattr(d, name).ctypes.data)
        if hits.size != 1:
            raise RuntimeError(f"mujoco {mujoco.__version__}: mjData.{name} not found once after time ({hits.size}x)")
        found[name] = int(hits[0])
    return found


@functools.cache
def check_mjdata_layout() -> None:
    """``RuntimeError`` naming the version when the installed MuJoCo's ``mjData`` is not the pinned one's layout.

    Checked once per process (cached), before the compiled callback first runs.
    """
    found = mjdata_word_offsets()
    if found != MJDATA_WORDS:
        raise RuntimeError(
            f"mujoco {mujoco.__version__}: its mjData layout {found} differs from the one the wagon's compiled "
            f"callback reads {MJDATA_WORDS} (mbs_models/mujoco/forces.py): install the pinned version "
            "(pip install -e '.[mujoco]')"
        )
