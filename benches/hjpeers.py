"""Pieces shared by the hj-reachability peer benchmarks, ``peers_b2.py`` and ``peers_hd.py``.

Both scripts set up the same kind of reach-avoid game in hj-reachability, read the time to
reach off the value in the same way, time both methods the same way, print the same machine
details and compare the two methods' solve times at equal error with the same interpolation.
Those pieces live here once so that the two scripts cannot drift apart in how they measure;
what differs between them (the games, the held-out points, the scoring, the tables' layout)
stays in each script.
"""

from __future__ import annotations

import hashlib
import math
import os
import platform
import subprocess
import time

import safeplan as sp

# ---------------------------------------------------------------------------------------
# Machine details
# ---------------------------------------------------------------------------------------


def git_commit(path: str) -> str:
    """Short commit of the checkout holding ``path``, ``+dirty`` if it has tracked changes.

    Printed with every run so that a result can be tied to the code that produced it.
    """
    try:
        out = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], cwd=path, capture_output=True, text=True,
            check=True,
        )
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"], cwd=path,
            capture_output=True, text=True, check=True,
        )
        return out.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def native_build(full_path: bool = False) -> str:
    """Fingerprint of the loaded native module: sha256 prefix and modification time.

    The commit alone does not say which build of ``_core`` ran (others may rebuild it);
    ``full_path`` names the file by its path rather than its base name.
    """
    path = sp._core.__file__
    try:
        with open(path, "rb") as fh:
            digest = hashlib.sha256(fh.read()).hexdigest()[:12]
        stamp = time.strftime("%Y-%m-%d %H:%M:%S", time.gmtime(os.path.getmtime(path)))
    except OSError:
        return "unknown"
    return f"{path if full_path else os.path.basename(path)} sha256 {digest}, built {stamp} UTC"


def load_average() -> str:
    """The 1/5/15-minute load average: timings on a shared machine mean little without it."""
    try:
        return "/".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        return "n/a"


def machine_line(commits: str) -> str:
    """The ``machine: ...`` line both scripts print first; ``commits`` says which code ran."""
    return (
        f"machine: {platform.machine()}, {os.cpu_count()} cores, Python "
        f"{platform.python_version()}, safeplan {sp.__version__}, {commits}, "
        f"load average {load_average()}"
    )


def hj_line() -> str:
    """hj-reachability's and JAX's versions, JAX's device and the solver settings used here."""
    import hj_reachability as hj
    import jax

    return (
        f"hj-reachability {hj.__version__}, JAX {jax.__version__} on "
        f"{jax.devices()[0].platform}, float32, accuracy 'high' (WENO3 + TVD-RK3)"
    )


def fmt(x, spec: str) -> str:
    """``format(x, spec)``, or ``-`` for a missing (``None`` or NaN) number in a table."""
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "-"
    return format(x, spec)


# ---------------------------------------------------------------------------------------
# hj-reachability
# ---------------------------------------------------------------------------------------


def hj_available() -> str | None:
    """The reason hj-reachability cannot run, or ``None`` if it can.

    The peers are optional: without hj-reachability the scripts say so and carry on.
    """
    try:
        import hj_reachability  # noqa: F401
        import jax  # noqa: F401
    except ImportError as exc:  # pragma: no cover - depends on the environment
        return f"hj-reachability / JAX not importable: {exc}"
    return None
