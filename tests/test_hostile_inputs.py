"""Odd and hostile inputs (o3dcage.testing.hostile_inputs): each one gives a verified cage or is
refused with one line naming the measured defect, as the case expects; never another exception."""
from __future__ import annotations

import pytest

import o3dcage
from o3dcage.errors import InvalidMeshError, O3dcageError
from o3dcage.testing import input_checks as check_inputs
from o3dcage.testing.hostile_inputs import write_cases


@pytest.fixture(scope="module")
def cases(tmp_path_factory):
    return write_cases(tmp_path_factory.mktemp("hostile"))


def test_every_case_gives_a_verified_box_or_one_named_defect(cases):
    """Through the API, with the fast box cage: what the input stage makes of each file."""
    for case in cases:
        try:
            result = o3dcage.generate_cage(case.path, overrides=["cage=obb"])
        except O3dcageError as error:
            assert case.expect in ("refuse", "either"), f"{case.name}: {error}"
            assert isinstance(error, InvalidMeshError) and "\n" not in error.message, case.name
            continue
        assert case.expect in ("cage", "either"), case.name
        assert result.verification.ok, case.name


@pytest.mark.slow
def test_the_script_runs_the_console_script_on_a_refused_and_a_cage_case(cases, tmp_path):
    by_name = {case.name: case for case in cases}
    refused = check_inputs.run_case(by_name["symlink loop"], "obb", tmp_path / "a", timeout=300)
    assert refused.passed and refused.code == 2 and "loop of links" in refused.line
    built = check_inputs.run_case(by_name["OBJ with n-gons"], "obb", tmp_path / "b", timeout=300)
    assert built.passed and built.code == 0 and built.line.startswith("verified cage: 12 faces")
    assert "| reader | OBJ with n-gons | cage | 0 |" in check_inputs.table([refused, built])
