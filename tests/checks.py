"""Assertions shared by the test files."""

import pytest

import safeplan as sp


def raises_documented(call, cls, fragment):
    """``call()`` raises ``cls`` (a SafeplanError, a ValueError) with ``fragment`` in it."""
    with pytest.raises(cls, match=fragment) as info:
        call()
    assert isinstance(info.value, sp.SafeplanError)
    assert isinstance(info.value, ValueError)
