# Slurm cluster preset (hydra-submitit-launcher): one o3dcage job per Slurm task.
#   o3dcage -m hydra/launcher=slurm input='meshes/*.obj' hydra.launcher.partition=cpu
# Every value below can be overridden as hydra.launcher.<key>=...
defaults:
  - submitit_slurm
  - _self_

# one mesh needs ~2 cores and a few GB; the medial-axis stages dominate
timeout_min: 60
cpus_per_task: 2
mem_gb: 8
tasks_per_node: 1
nodes: 1
# at most this many array tasks run at once
array_parallelism: 64
# requeue a job killed by the time limit this many times
max_num_timeout: 1
partition: null
account: null
# e.g. ["module load python/3.11", "source .venv/bin/activate"]
setup: null
submitit_folder: ${hydra.sweep.dir}/.submitit/%j
