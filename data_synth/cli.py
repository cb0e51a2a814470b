"""``o3dcage-synth``: write a labelled synthetic dataset (Hydra-configured).

    o3dcage-synth n=2000 families=[humanoid,hand] output.dir=DIR [output.format=ply] seed=0 [medial=false] [workers=2]

Runs from an installed package (config ``pkg://o3dcage.conf``) and from a
checkout (``python -m data_synth.cli ...`` from anywhere: falls back to the
checkout's ``conf/`` directory when ``o3dcage.conf`` is not importable).
Configuration and input errors print one line on stderr and exit with 2.
``out=`` is the old spelling of ``output.dir=`` (see :mod:`o3dcage.apps.overrides`).
"""
from __future__ import annotations

import importlib.util
import sys
import time
from pathlib import Path
from typing import Any

from o3dcage.apps.overrides import CommandLine, KeyAlias, prepare_argv
from o3dcage.errors import O3dcageError

from .config import register_configs, rewrite_overrides, to_object

#: ``out=`` is the old ``output.dir=``; ``medial=<bool>`` is ``medial.enabled=<bool>``
SYNTH_COMMAND_LINE = CommandLine(
    "o3dcage-synth", aliases=(KeyAlias("out", "output.dir"),), rewrite=rewrite_overrides
)


def config_path() -> str:
    """Hydra config path: the installed ``o3dcage.conf`` package, else the checkout's conf/."""
    try:
        if importlib.util.find_spec("o3dcage.conf") is not None:
            return "pkg://o3dcage.conf"
    except ModuleNotFoundError:
        pass
    checkout = Path(__file__).resolve().parent.parent / "conf"
    if (checkout / "synth.yaml").is_file():
        return str(checkout)
    raise O3dcageError("cannot find the config: neither package o3dcage.conf nor a checkout conf/synth.yaml")


def _run(cfg: Any) -> None:
    from .dataset import write_dataset

    try:
        config = to_object(cfg)
        start, cpu = time.perf_counter(), time.process_time()
        manifest = write_dataset(config)
    except O3dcageError as exc:
        print(f"o3dcage-synth: error: {exc}", file=sys.stderr)
        sys.exit(2)
    elapsed, cpu = time.perf_counter() - start, time.process_time() - cpu
    n = manifest["count"]
    print(
        f"o3dcage-synth: wrote {n} shapes to {config.output.dir} in {elapsed:.1f} s wall "
        f"({n / max(elapsed, 1e-9):.2f} shapes/s; main-process CPU {cpu:.1f} s), "
        f"medial={'on' if config.medial.enabled else 'off'}"
    )


def main() -> None:
    """Console entry point."""
    import hydra

    register_configs()
    try:
        path = config_path()
    except O3dcageError as exc:
        print(f"o3dcage-synth: error: {exc}", file=sys.stderr)
        sys.exit(2)
    prepare_argv(SYNTH_COMMAND_LINE)
    hydra.main(config_path=path, config_name="synth", version_base=None)(_run)()


if __name__ == "__main__":
    main()
