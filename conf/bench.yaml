# Config of `o3dcage-bench` (typed by o3dcage.apps.bench.BenchConfig).
#   o3dcage-bench                         # ../shared/meshes when present, else a synthetic set
#   o3dcage-bench input=DIR output.dir=DIR limit=5 methods=[default,obb]
#   o3dcage-bench 'overrides=[verify.self_intersection=false]'
# `meshes=` and `out=` are the old spellings of `input=` and `output.dir=`.
defaults:
  - base_bench
  - _self_

# folder of meshes (top-level files); null = ../shared/meshes beside the checkout, else synthetic
input: null
output:
  dir: bench_output
  # cages/<mesh>.<method>.<format> in output.dir; null = no cage files
  format: obj
# the generated page: auto = docs/benchmarks.md of the checkout when run from one; null = none
docs: auto
# a stamped copy of results.json per run: auto = benchmarks/history of the checkout; null = none
history: auto
# `default` = the cage method conf/config.yaml selects; duplicates run once
methods: [default, hull, obb]
# extra o3dcage overrides for every run
overrides: []
limit: null
thumbnails: true
progress: true
# each (mesh, method) run in its own process: a crash or hang costs only that run
isolate: true
# seconds per run before it is stopped and recorded as Timeout; null = no limit
timeout_s: 900.0
# runs at once
jobs: 1
synthetic:
  families: [humanoid, hand, quadruped, octopus, chair, table, airplane]
  seeds: 1
  character: true
# the bend test of cage-based deformation (bend.json, bend.md): `bend.enabled=true`
bend:
  enabled: false
  families: [humanoid, hand, quadruped, octopus, chair, table, airplane]
  seeds: 10
  seed_start: 0
  methods: [mat, hull, obb]
  angle: 45.0
  overrides: []

hydra:
  run:
    dir: ${output.dir}
  output_subdir: .hydra
  job:
    chdir: false
