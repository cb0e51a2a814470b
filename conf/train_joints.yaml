# Training of the PointNet++ joint regressor (scripts/train_joints.py).
# Typed by o3dcage.joints.train.training.TrainJointsConfig.
defaults:
  - base_train_joints
  - override hydra/job_logging: stdout
  - _self_

seed: 0
cache: /tmp/o3dcage_joints
train_seeds: [0, 270]
val_seeds: [270, 300]
threads: 1
optim:
  epochs: 26
  batch_size: 8

hydra:
  run:
    dir: ${cache}/hydra/${now:%Y-%m-%d_%H-%M-%S}
  output_subdir: null
  job:
    chdir: false
