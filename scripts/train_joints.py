"""Train the PointNet++ joint regressor on data_synth shapes and write the shipped weights.

    nice .venv/bin/python scripts/train_joints.py [seed=0] [optim.epochs=12] [out=PATH] [workers=2]

Config: conf/train_joints.yaml, typed by o3dcage.joints.train.training.TrainJointsConfig.
Examples are cached under ``cache`` (default /tmp/o3dcage_joints, never in the repository).
Writes ``out`` (default o3dcage/joints/weights/joints_pointnet2.pt) and a JSON card beside it.
"""
from __future__ import annotations

import sys
from pathlib import Path

CONF = Path(__file__).resolve().parent.parent / "conf"


def _run(cfg) -> None:
    from omegaconf import OmegaConf

    from o3dcage.joints.train.training import run_training

    card = run_training(OmegaConf.to_object(cfg), log=lambda s: print(s, flush=True))
    print(f"validation F1@0.05: {card['validation']['all']['f1']:.3f}")


def main() -> None:
    import hydra

    from o3dcage.joints.train.training import register_train_config

    register_train_config()
    hydra.main(config_path=str(CONF), config_name="train_joints", version_base=None)(_run)()


if __name__ == "__main__":
    sys.exit(main())
