"""Real numbers at the Python edge.

NumPy converts complex numbers to float64 by dropping the imaginary part with a mere
``ComplexWarning``; a planner fed a truncated state answers for another state. These helpers
refuse complex input with the project's exception instead, as the native binding does.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from .exceptions import InvalidParameterError


def _refuse_complex(value: Any, name: str) -> None:
    if isinstance(value, complex) or np.iscomplexobj(value):
        raise InvalidParameterError(f"{name} must hold real numbers, got complex values")


def real_array(value: Any, name: str) -> NDArray[np.float64]:
    """``value`` as a float64 array; complex input raises :class:`InvalidParameterError`."""
    _refuse_complex(value, name)
    return np.asarray(value, dtype=np.float64)


def real(value: Any, name: str) -> float:
    """``value`` as a float; complex input raises :class:`InvalidParameterError`."""
    _refuse_complex(value, name)
    return float(value)
