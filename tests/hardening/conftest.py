"""Fixtures for the hardening suite (bad, hostile and random input; faults).

Every test here runs under the ``watchdog`` of ``tests/conftest.py`` (300 s unless marked
``@pytest.mark.watchdog(seconds)``): a hang, even in compiled code, ends the run with a traceback.

- ``valid``: ``valid(w, n)`` asserts weights are ``(n,)`` float64, finite and in [0, 1], and
  returns them.
- ``quiet_logs``: silences logging for a module (trimesh logs every broken file it is fed).
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterator

import numpy as np
import pytest


@pytest.fixture(autouse=True)
def _hang_guard(watchdog: None) -> None:
    """Every hardening test under the watchdog."""


def _valid(w: np.ndarray, n: int) -> np.ndarray:
    w = np.asarray(w)
    assert w.shape == (n,) and w.dtype == np.float64
    assert np.isfinite(w).all(), "NaN or inf weights"
    assert w.min() >= 0.0 and w.max() <= 1.0
    return w


@pytest.fixture
def valid() -> Callable[[np.ndarray, int], np.ndarray]:
    """``valid(w, n)``: weights (n,) float64, finite and in [0, 1] (see the module docstring)."""
    return _valid


@pytest.fixture(scope="module")
def quiet_logs() -> Iterator[None]:
    """No logging while the module runs."""
    logging.disable(logging.CRITICAL)
    yield
    logging.disable(logging.NOTSET)
