"""Optional dependencies (setup.py extras, tagged in requirements.txt): a clear one-line error
naming the extra instead of an ImportError traceback."""

from __future__ import annotations

import importlib.util

from quad_common.params import ParamError

#: extra name -> (module it provides, what needs it)
EXTRAS = {"mujoco": ("mujoco", "the MuJoCo vehicle (--vehicle mujoco)")}


def require(extra: str) -> None:
    """Raise ParamError (exit 2, one line) if the module of ``extra`` is not installed."""
    module, what = EXTRAS[extra]
    if importlib.util.find_spec(module) is None:
        raise ParamError(f"{what} needs the optional package '{module}', which is not "
                         f"installed: pip install 'quad_control[{extra}]'")


def check_vehicle(vehicle: str | None) -> None:
    """:func:`require` the extra a built-in ``--vehicle`` name needs (if any)."""
    if vehicle in EXTRAS:
        require(vehicle)
