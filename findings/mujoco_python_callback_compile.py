"""Finding: with a Python passive-force callback installed, MuJoCo's Python bindings cannot compile a model.

``mujoco.set_mjcb_passive`` takes a Python callable or a C function pointer. While a Python callable is installed,
``MjModel.from_xml_string`` of any model with a degree of freedom fails with ``ValueError: Error: engine error:
Python exception raised``, and the callable is never called. Compiling runs MuJoCo's pipeline (``mj_setConst``
evaluates the model), which calls the global callback; presumably the bindings find no Python object for the
model being compiled and raise before reaching the callable. With no callback,
or with a C function pointer (here a ``ctypes`` one that does nothing), the same model compiles. A user who
installs a Python callback therefore has to compile every model before installing it, or uninstall it around
each compilation.

Run: ``python findings/mujoco_python_callback_compile.py``; prints one JSON line: ``engine``, ``mujoco_version``,
``python_callback_error`` (the error text, or null when it compiled), ``python_callback_calls`` (how often the
callable ran while compiling), ``compiles_without_callback``, ``compiles_with_c_callback``, ``finding`` and
``study_action`` (in words) and ``reproduces`` (the Python callback's compilation failed while the other two
compiled). Only MuJoCo and the standard library are used.
"""

from __future__ import annotations

import ctypes
import json

import mujoco

#: The smallest model with a degree of freedom: one body on a slide joint with explicit inertia.
XML = ('<mujoco><worldbody><body><joint type="slide" axis="0 0 1"/>'
       '<inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/></body></worldbody></mujoco>')

PASSIVE = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p)


def _compiles() -> bool:
    mujoco.MjModel.from_xml_string(XML)
    return True


def main() -> None:
    calls: list[float] = []

    def python_callback(m: mujoco.MjModel, d: mujoco.MjData) -> None:
        calls.append(d.time)

    c_callback = PASSIVE(lambda m, d: None)
    error: str | None = None
    mujoco.set_mjcb_passive(python_callback)
    try:
        mujoco.MjModel.from_xml_string(XML)
    except ValueError as exc:
        error = str(exc)
    mujoco.set_mjcb_passive(None)
    without = _compiles()
    mujoco.set_mjcb_passive(c_callback)
    with_c = _compiles()
    mujoco.set_mjcb_passive(None)
    print(json.dumps({
        "engine": "MuJoCo", "mujoco_version": mujoco.__version__,
        "python_callback_error": error, "python_callback_calls": len(calls),
        "compiles_without_callback": without, "compiles_with_c_callback": with_c,
        "finding": "While a Python callable is installed as mjcb_passive, MjModel.from_xml_string fails with "
                   "'engine error: Python exception raised' without calling it (compiling runs the pipeline, "
                   "which calls the callback for a model the bindings do not own yet).",
        "study_action": "The wagon's callback is a compiled C function (a numba cfunc), installed before any model "
                        "is compiled; the Python callback that the study measures against it is installed only "
                        "after its model is compiled (mbs_models/mujoco/forces.py, compile_xml).",
        "reproduces": bool(error is not None and without and with_c),
    }))


if __name__ == "__main__":
    main()
