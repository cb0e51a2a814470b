"""Config schema of ``o3dcage-synth`` (the YAML is ``conf/synth.yaml``).

Registered in Hydra's ConfigStore as ``base_synth`` by :func:`register_configs`,
which the CLI calls before composing; nothing here starts Hydra on import.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Optional, Sequence

from o3dcage.config import MedialConfig, MeshFormat, SamplingConfig
from o3dcage.errors import ConfigError

from .families import FAMILIES


@dataclass
class SynthMedialConfig(MedialConfig):
    """The medial stage of the dataset writer: o3dcage's MedialConfig plus two switches.

    On the command line ``medial=false`` is shorthand for ``medial.enabled=false``.
    """

    #: compute the medial axis of every shape (needs o3dcage.mesh.sampling / o3dcage.medial.shrinking_ball)
    enabled: bool = True
    #: keep at most this many medial balls per shape (seeded subsample); 0 = all
    keep: int = 4096


#: mesh formats that keep the vertex order the labels index
LABEL_SAFE_FORMATS = (MeshFormat.ply, MeshFormat.obj, MeshFormat.off)


@dataclass
class SynthOutputConfig:
    """Where the dataset goes and in what mesh format."""

    #: output directory (created; existing files of the same names are replaced)
    dir: str = "synth_data"
    #: format of ``meshes/<name>.<format>``: ply, obj or off
    format: MeshFormat = MeshFormat.ply


@dataclass
class SynthConfig:
    #: number of shapes; shape i has family ``families[i % len(families)]`` and seed ``seed + i``
    n: int = 100
    families: list[str] = field(default_factory=lambda: list(FAMILIES))
    output: SynthOutputConfig = field(default_factory=SynthOutputConfig)
    seed: int = 0
    #: random global rotation of every shape
    rotate: bool = True
    #: scale of the random joint bends (0 = rest pose)
    pose: float = 1.0
    #: circular segments of the primitives; null = the family default
    segments: Optional[int] = None
    #: worker processes (1 = in-process); the output does not depend on it
    workers: int = 1
    #: show a tqdm progress bar
    progress: bool = True
    sampling: SamplingConfig = field(default_factory=SamplingConfig)
    medial: SynthMedialConfig = field(default_factory=SynthMedialConfig)


def register_configs() -> None:
    """Store the schema as ``base_synth`` (idempotent; call before composing)."""
    from hydra.core.config_store import ConfigStore

    ConfigStore.instance().store(name="base_synth", node=SynthConfig)


def validate(cfg: SynthConfig) -> None:
    """Range checks; raises ConfigError naming the bad value."""
    unknown = [f for f in cfg.families if f not in FAMILIES]
    fmt = getattr(cfg.output.format, "value", cfg.output.format)
    safe_formats = [f.value for f in LABEL_SAFE_FORMATS]
    checks: list[tuple[bool, str]] = [
        (cfg.n >= 1, f"n must be >= 1, got {cfg.n}"),
        (len(cfg.families) >= 1, "families must name at least one family"),
        (not unknown, f"unknown families {unknown}; choose from {list(FAMILIES)}"),
        (cfg.pose >= 0, f"pose must be >= 0, got {cfg.pose}"),
        (cfg.segments is None or cfg.segments >= 8, f"segments must be >= 8, got {cfg.segments}"),
        (cfg.medial.keep >= 0, f"medial.keep must be >= 0, got {cfg.medial.keep}"),
        (cfg.workers >= 1, f"workers must be >= 1, got {cfg.workers}"),
        (bool(cfg.output.dir), "output.dir must name a directory"),
        (fmt in safe_formats, f"output.format must be one of {safe_formats} (the labels index the mesh's "
         f"vertices), got {fmt}"),
    ]
    for ok, message in checks:
        if not ok:
            raise ConfigError(message)


def to_object(cfg: Any) -> SynthConfig:
    """DictConfig -> validated SynthConfig."""
    from omegaconf import OmegaConf

    obj = cfg if isinstance(cfg, SynthConfig) else OmegaConf.to_object(cfg)
    validate(obj)
    return obj


_BOOL_WORDS = {"true", "false", "on", "off", "yes", "no", "1", "0"}


def rewrite_overrides(overrides: Sequence[str]) -> list[str]:
    """``medial=<bool>`` -> ``medial.enabled=<bool>`` (``medial`` is also a config group)."""
    out = []
    for item in overrides:
        key, sep, value = item.partition("=")
        if sep and key.lstrip("+~") == "medial" and value.strip().lower() in _BOOL_WORDS:
            out.append(f"medial.enabled={value}")
        else:
            out.append(item)
    return out
