"""The installed package holds every subpackage of the source tree."""
from __future__ import annotations

import tomllib

from tests.shared import REPO


def test_every_subpackage_is_listed_in_pyproject():
    listed = set(tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {
        ".".join(init.parent.relative_to(REPO).parts)
        for init in (REPO / "o3dcage").rglob("__init__.py")
    }
    assert found, "no subpackage found under o3dcage/"
    assert found - listed == set()
