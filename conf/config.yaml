# Main config of `o3dcage`. Every value is typed by o3dcage.config.Config.
# Override anything on the command line: `o3dcage input=mesh.obj cage=obb seed=1`.
defaults:
  - base_config
  - sampling: default
  - medial: default
  - skeleton: default
  - joints: pointnet2
  - sections: default
  - symmetry: auto
  - cage: mat
  - inflate: default
  - verify: default
  - output: default
  - deform: mvc
  - _self_

seed: 0

run:
  timeout_s: 1800.0     # a stage still running this long after the start stops with an error (null: none)
  max_memory_gb: null   # refuse runs estimated above this (null: 80 % of the machine's memory)

hydra:
  run:
    dir: outputs/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweep:
    dir: multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
  callbacks:
    # after `o3dcage -m ...`: sweep_summary.json/.md (+ pareto.png) in the sweep dir
    sweep_summary:
      _target_: o3dcage.apps.sweep.SweepSummary
