# Config of `o3dcage-deform mesh=PATH cage=PATH deformed_cage=PATH output.dir=DIR`
# (typed by o3dcage.config.DeformAppConfig; `input=` is another spelling of `mesh=`).
#   o3dcage-deform mesh=m.obj cage=c.obj deformed_cage=c2.obj output.dir=out deform=green
#   o3dcage-deform mesh=m.obj cage=c.obj deformed_cage=c3.obj binding=out/binding.npz output.dir=out3
defaults:
  - base_deform_app
  - deform: mvc
  - output: default
  - _self_

mesh: null
cage_path: null
deformed_cage: null
binding: null

hydra:
  run:
    dir: outputs/deform/${now:%Y-%m-%d}/${now:%H-%M-%S}
  job:
    chdir: false
