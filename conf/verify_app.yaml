# Config of `o3dcage-verify input=MESH cage=CAGE` (`mesh=` is the old spelling of `input=`).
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
