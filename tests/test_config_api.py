"""Config composition is shared by CLI and API; the public API works on arrays."""
from __future__ import annotations

import dataclasses
import subprocess
import sys
import zipfile
from pathlib import Path
from typing import Any, Iterator, get_type_hints

import numpy as np
import pytest
from o3dcage.testing.analytic_shapes import sphere_arrays
from tests.shared import REPO
from omegaconf import OmegaConf

import o3dcage
from o3dcage.config import (
    BendAppConfig,
    CageMethod,
    Config,
    DecimateConfig,
    DeformAppConfig,
    InflateConfig,
    SplitConfig,
    VerifyAppConfig,
    compose,
    rewrite_overrides,
    to_object,
)
from o3dcage.errors import ConfigError

CONF = REPO / "conf"


def test_compose_and_overrides():
    cfg = to_object(compose(["cage=obb", "seed=3", "input=mesh.obj", "verify.volume_tolerance=0.5"]))
    assert cfg.cage.method == CageMethod.obb and cfg.seed == 3
    assert cfg.input.path == "mesh.obj" and cfg.verify.volume_tolerance == 0.5


def test_bad_config_raises_config_error():
    with pytest.raises(ConfigError):
        compose(["cage=nonexistent"])
    with pytest.raises(ConfigError):
        compose(["sampling.points=lots"])
    with pytest.raises(ConfigError, match=r"cage\.offset must be >= 0, got -1"):
        to_object(compose(["cage.offset=-1"]))
    with pytest.raises(ConfigError, match=r"inflate\.mesh_collapse\.level .*got 9"):
        to_object(compose(["inflate.mesh_collapse.level=9"]))  # above decimate.cap_levels: never reached
    with pytest.raises(ConfigError, match=r"inflate\.decimate\.cap_growth must be >= 1, got 0\.5"):
        to_object(compose(["inflate.decimate.cap_growth=0.5"]))
    with pytest.raises(ConfigError, match=r"inflate\.shrink\.sweeps_between .*got 5"):
        to_object(compose(["inflate.shrink.sweeps_between=5"]))  # more than shrink.sweeps (4)
    assert to_object(compose(["inflate.shrink.sweeps_between=0"])).inflate.shrink.sweeps_between == 0


def test_range_checks_run_in_the_dataclasses():
    """The checks live in ``__post_init__``: a schema built by hand refuses a bad value
    as the composed config does (OmegaConf.to_object builds through the constructor)."""
    with pytest.raises(ConfigError, match=r"inflate\.split\.depth must be >= 0, got -1"):
        SplitConfig(depth=-1)
    with pytest.raises(ConfigError, match=r"inflate\.split\.depth must be >= 0, got -1"):
        to_object(compose(["inflate.split.depth=-1"]))
    with pytest.raises(ConfigError, match=r"inflate\.mesh_collapse\.level"):
        InflateConfig(decimate=DecimateConfig(cap_levels=0))  # mesh_collapse.level 1 is never reached
    with pytest.raises(ConfigError, match=r"sampling\.points must be >= 1000, got 10"):
        to_object(compose(["sampling.points=10"]))


def test_inflate_overrides_top_level_and_nested():
    cfg = to_object(compose(["inflate.max_faces=100", "inflate.decimate.max_cost=0.01", "inflate.eq5.support=part",
                             "inflate.methods=[eq5,hull]"])).inflate
    assert cfg.max_faces == 100 and cfg.decimate.max_cost == 0.01 and cfg.eq5.support.value == "part"
    assert [m.value for m in cfg.methods] == ["eq5", "hull"]
    assert cfg.decimate.cap_levels == DecimateConfig().cap_levels  # the rest keep their defaults
    with pytest.raises(ConfigError):
        compose(["inflate.decimate_max_cost=0.01"])  # the flat spelling is gone


# ------------------------------------------------------------- one source of defaults

#: the keys an option file or app config sets on purpose away from its schema's defaults;
#: every other value in conf/ must be the default of the dataclass that types it
DELIBERATE: dict[str, set[str]] = {
    "cage/hull.yaml": {"method"},
    "cage/obb.yaml": {"method"},
    "joints/manual.yaml": {"method"},
    "joints/radius.yaml": {"method"},
    "symmetry/off.yaml": {"mode"},
    "symmetry/plane.yaml": {"mode", "plane"},
    "deform/green.yaml": {"method"},
    "output/debug.yaml": {"debug"},
    "synth.yaml": {"sampling.points"},  # the training set needs far fewer samples than a cage run
}


def _app_schemas() -> dict[str, type]:
    """The schema of every primary config in conf/ (the ``base_*`` node of its defaults list)."""
    from data_synth.config import SynthConfig
    from o3dcage.apps.bench import BenchConfig
    from o3dcage.joints.train.training import TrainJointsConfig

    return {"config.yaml": Config, "verify_app.yaml": VerifyAppConfig, "bench.yaml": BenchConfig,
            "synth.yaml": SynthConfig, "train_joints.yaml": TrainJointsConfig,
            "deform_app.yaml": DeformAppConfig, "bend_app.yaml": BendAppConfig}


def _schema_of(name: str) -> type:
    """The dataclass that types conf/<name>: a primary config's schema, or for a group
    option (``group/option.yaml``) the type of Config's field of that group."""
    if "/" not in name:
        return _app_schemas()[name]
    return get_type_hints(Config)[name.split("/", 1)[0]]


def _differences(a: Any, b: Any, prefix: str = "") -> Iterator[str]:
    """Dotted keys where two dataclass trees differ."""
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if dataclasses.is_dataclass(x):
            yield from _differences(x, y, f"{prefix}{f.name}.")
        elif x != y:
            yield prefix + f.name


def _yaml_files() -> list[str]:
    return sorted(str(p.relative_to(CONF)) for p in CONF.rglob("*.yaml") if p.relative_to(CONF).parts[0] != "hydra")


def _group_defaults() -> dict[str, str]:
    """group -> the option conf/config.yaml selects."""
    out = {}
    for item in OmegaConf.to_container(OmegaConf.load(CONF / "config.yaml"))["defaults"]:
        if isinstance(item, dict):
            (group, option), = item.items()
            out[group] = option
    return out


def test_every_config_file_has_its_schema():
    schemas = {f.name for f in dataclasses.fields(Config)}
    for name in _yaml_files():
        assert name in _app_schemas() or name.split("/", 1)[0] in schemas, name
    for group in {n.split("/", 1)[0] for n in _yaml_files() if "/" in n}:
        assert group in _group_defaults(), f"conf/{group}/ has no default in conf/config.yaml"
    assert set(DELIBERATE) <= set(_yaml_files())


@pytest.mark.parametrize("name", _yaml_files())
def test_yaml_values_are_the_dataclass_defaults(name):
    """Every value in conf/ equals the default of the dataclass field it sets: the
    default option of each group (the one conf/config.yaml selects) is the
    dataclass exactly, the other options and the app configs differ from it in
    the keys they set on purpose (DELIBERATE) and in nothing else."""
    schema = _schema_of(name)
    raw = OmegaConf.load(CONF / name)
    for key in ("defaults", "hydra"):
        raw.pop(key, None)
    built = OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(schema), raw))
    differ = set(_differences(built, schema()))
    if "/" in name:
        group, option = name[: -len(".yaml")].split("/", 1)
        if _group_defaults()[group] == option:
            assert differ == set(), f"conf/{name} (the default {group}) differs from {schema.__name__} in {differ}"
            return
    assert differ == DELIBERATE.get(name, set()), f"conf/{name}: differs from {schema.__name__}'s defaults in {differ}"


def test_input_glob_rewrite(tmp_path):
    for name in ("b.obj", "a.obj", "c.ply"):
        (tmp_path / name).write_text("x")
    out = rewrite_overrides([f"input={tmp_path}/*.obj", "cage=obb"])
    assert out == [f"input.path={tmp_path}/a.obj,{tmp_path}/b.obj", "cage=obb"]


def test_api_generate_and_verify_on_arrays():
    v, f = sphere_arrays(2.0, 32)
    v = v + [5.0, 0.0, 0.0]
    result = o3dcage.generate_cage((v, f), overrides=["cage=hull"])
    assert result.verification.ok and result.method == "hull"
    # the result is in the input's own coordinates
    assert np.allclose(result.cage.vertices.mean(axis=0), [5.0, 0.0, 0.0], atol=0.1)
    assert result.verification.mesh_volume == pytest.approx(4 / 3 * np.pi * 8, rel=0.03)  # 32-segment polyhedron
    facts = o3dcage.verify_cage((v, f), result.cage)
    assert facts.ok and facts.faces == len(result.cage.faces)


def test_wheel_ships_the_config_tree(tmp_path):
    r = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(tmp_path), str(REPO)],
        capture_output=True, text=True, timeout=300,
    )
    assert r.returncode == 0, r.stderr
    wheel = next(Path(tmp_path).glob("o3dcage-*.whl"))
    names = set(zipfile.ZipFile(wheel).namelist())
    assert "o3dcage/conf/config.yaml" in names and "o3dcage/conf/cage/hull.yaml" in names
    assert "o3dcage/conf/verify_app.yaml" in names and "data_synth/__init__.py" in names


def test_input_paths_with_spaces_and_other_letters_are_quoted_for_hydra(tmp_path):
    odd = tmp_path / "it's a ÆØÅ 模型.obj"
    odd.write_text("x")
    plain = tmp_path / "plain.obj"
    (out,) = rewrite_overrides([f"input={odd}"])
    assert out == "input.path='" + str(odd).replace("'", "\\'") + "'"
    assert rewrite_overrides([f"input={plain}"]) == [f"input.path={plain}"]
    cfg = to_object(compose([out]))
    assert cfg.input.path == str(odd)
