# Ray preset (hydra-ray-launcher): jobs run as Ray tasks on an existing cluster
# (ray start --head on one node, ray start --address=HEAD:6379 on the others), or on a
# local Ray instance when RAY_ADDRESS is unset.
#   RAY_ADDRESS=HEAD:6379 o3dcage -m hydra/launcher=ray_cluster input='meshes/*.obj'
# (named ray_cluster because `ray` is the plugin's own base config, extended here)
defaults:
  - ray
  - _self_

ray:
  init:
    # null = start / join a local Ray instance
    address: ${oc.env:RAY_ADDRESS,null}
  remote:
    # cores and memory (bytes) reserved per o3dcage job
    num_cpus: 2
    memory: 8000000000
    max_calls: 1
