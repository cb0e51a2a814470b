"""Property test: a corrupted mesh file is read into a valid shape or refused with one named
defect; never another exception, never a hang.

The corruptions start from valid files of every format: the file cut short, bytes flipped, the
wrong extension, another format's bytes under a known extension. ``O3DCAGE_CORRUPT_EXAMPLES``
sets how many files one run tries (default 60; the robustness figure is measured with 500).
"""
from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from o3dcage.config import InputConfig  # noqa: E402
from o3dcage.errors import O3dcageError  # noqa: E402
from o3dcage.mesh.io import write_mesh  # noqa: E402
from o3dcage.mesh.shape import load_shape  # noqa: E402
from o3dcage.testing.analytic_shapes import sphere_arrays  # noqa: E402

EXAMPLES = int(os.environ.get("O3DCAGE_CORRUPT_EXAMPLES", "60"))
SUFFIXES = (".obj", ".off", ".ply", ".stl", ".glb")


def _valid_files() -> dict[str, bytes]:
    """The bytes of one small closed mesh in every format."""
    v, f = sphere_arrays(1.0, 12)
    out = {}
    with tempfile.TemporaryDirectory() as folder:
        for suffix in SUFFIXES:
            out[suffix] = write_mesh(Path(folder) / f"ball{suffix}", v, f).read_bytes()
    return out


VALID = _valid_files()


@st.composite
def corrupted(draw) -> tuple[str, bytes]:
    """(suffix, bytes) of a corrupted file."""
    source = draw(st.sampled_from(SUFFIXES))
    data = bytearray(VALID[source])
    kind = draw(st.sampled_from(("truncate", "flip", "extension", "both")))
    if kind in ("truncate", "both"):
        data = data[: draw(st.integers(0, len(data) - 1))]
    if kind in ("flip", "both") and data:
        for _ in range(draw(st.integers(1, 24))):
            at = draw(st.integers(0, len(data) - 1))
            data[at] = draw(st.integers(0, 255))
    suffix = draw(st.sampled_from(SUFFIXES)) if kind == "extension" else source
    return suffix, bytes(data)


@settings(max_examples=EXAMPLES, deadline=20_000, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(corrupted())
def test_a_corrupted_file_loads_or_is_refused_with_one_line(case):
    suffix, data = case
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / f"corrupted{suffix}"
        path.write_bytes(data)
        try:
            shape = load_shape(path, InputConfig())
        except O3dcageError as error:
            assert error.message and "\n" not in error.message
            return
    assert len(shape.faces) >= 4 and np.isfinite(shape.vertices).all()
    assert shape.volume > 0
