# Config of `o3dcage-verify mesh=PATH cage=PATH`.
defaults:
  - base_verify_app
  - verify: default
  - output: default
  - _self_

hydra:
  run:
    dir: outputs/verify/${now:%Y-%m-%d}/${now:%H-%M-%S}
  job:
    chdir: false
