# Config of `o3dcage-synth` (procedural labelled shapes). Typed by data_synth.config.SynthConfig.
# Example: `o3dcage-synth n=2000 families=[humanoid,hand] output.dir=DIR seed=0 medial=false workers=2`
defaults:
  - base_synth
  - sampling@sampling: default
  - medial: default
  - override hydra/job_logging: stdout
  - _self_

n: 100
output:
  dir: synth_data
  # meshes/<name>.<format>: ply, obj or off (formats that keep the vertex order the labels index)
  format: ply
seed: 0
medial:
  # medial=false on the command line skips the medial stage (= medial.enabled=false)
  enabled: true
  keep: 4096
# the training set needs far fewer samples than a cage run
sampling:
  points: 20000

hydra:
  run:
    dir: ${output.dir}
  output_subdir: null
  job:
    chdir: false
