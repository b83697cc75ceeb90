"""strapdown — body-mounted inertial sensors to inertial position and orientation.

Conventions (used everywhere in the package)
--------------------------------------------
* Quaternions are Hamilton, **scalar first** ``[w, x, y, z]``, rotating body
  vectors into inertial axes: ``v_i = q ⊗ v_b ⊗ q⁻¹ = C v_b``.
* ``q̇ = ½ q ⊗ (0, ω_b)`` with ω_b the body-axis angular velocity (rad/s).
* Gravity is an inertial vector, default ``(0, 0, −9.80665)`` m/s² (z up).
  A specific-force accelerometer reads ``f_b = Cᵀ(a − g)``: +9.81 m/s² on the
  up axis at rest.
* SI units: s, m, m/s, m/s², rad, rad/s, rad/s².

Quick start::

    import strapdown as sd
    sc = sd.scenarios.get("sled")
    rec = sd.reconstruct(sc.trial, sc.initial)
    rec.position, rec.quaternion, rec.euler("ZYX")
"""

from . import quaternion, scenarios
from . import injury
from . import arrays, filters
from .mount import Mount
from . import batch
from .notebook import show
from .euler import EulerIntegration
from .io import Loaded, read, write
from .reconstruct import DEFAULT_GRAVITY, STANDARD_GRAVITY, Reconstruction, integrate_euler, reconstruct
from .trial import InitialState, InputError, Trial

__version__ = "0.1.0"

__all__ = [
    "Trial",
    "InitialState",
    "InputError",
    "Reconstruction",
    "EulerIntegration",
    "reconstruct",
    "integrate_euler",
    "read",
    "write",
    "Loaded",
    "scenarios",
    "quaternion",
    "injury",
    "arrays",
    "filters",
    "Mount",
    "gait",
    "noise",
    "zupt",
    "batch",
    "show",
    "DEFAULT_GRAVITY",
    "STANDARD_GRAVITY",
    "__version__",
]

#: Subpackages imported on first use: the ZUPT filter compiles with numba, whose import alone
#: costs more than the rest of ``import strapdown``.
_LAZY = ("gait", "noise", "zupt")


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        return importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module 'strapdown' has no attribute '{name}'")
