# Config of `o3dcage-bend input=PATH joint=K angle=DEG [cage=PATH] output.dir=DIR`
# (typed by o3dcage.config.BendAppConfig: the pipeline's config plus the bend).
#   o3dcage-bend input=mesh.obj joint=2 angle=45 output.dir=out
#   o3dcage-bend 'joint=[0.47,1.47,0]' angle=60 output.dir=out     # the built-in character
#   o3dcage-bend input=mesh.obj cage=out/cage.obj joint=0 angle=30 deform=green
# `cage=mat|hull|obb` selects how the cage is built; any other `cage=` value is a cage file to reuse.
defaults:
  - base_bend_app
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
cage_path: null
joint: null
angle: 45.0
axis: null

hydra:
  run:
    dir: outputs/bend/${now:%Y-%m-%d}/${now:%H-%M-%S}
  job:
    chdir: false
