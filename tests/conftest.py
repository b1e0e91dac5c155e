"""Shared fixtures. The helpers themselves live in :mod:`support` (imported again here for
tests that still take them from ``conftest``)."""

from __future__ import annotations

from pathlib import Path

import pytest

from support import (  # noqa: F401 - re-exported for the tests that import from conftest
    REPO,
    SAMPLE,
    SHARED,
    cylinder_surface,
    icosphere,
    parametric_grid,
    plane_surface,
    shared_path,
    sphere_surface,
    torus_surface,
)


@pytest.fixture
def sample_mesh_path() -> Path:
    return SAMPLE
