"""Skip the ``shared``-marked tests when ../shared/meshes is absent."""
from __future__ import annotations

import pytest

from tests.shared import SHARED_MESHES


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Mark the tests marked ``shared`` as skipped when ../shared/meshes is not present."""
    if SHARED_MESHES.is_dir():
        return
    skip = pytest.mark.skip(reason="../shared/meshes not present")
    for item in items:
        if item.get_closest_marker("shared") is not None:
            item.add_marker(skip)
