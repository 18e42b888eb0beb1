# WPN C/C (paper Table 1; distance continuous, offset continuous), DD-PPO from scratch at paper scale (base-ppo.yaml).
# Launch: torchrun --nproc_per_node=<GPUs> --no-python waypoint-vln train --config wpn-cc
base: base-ppo.yaml
name: wpn-cc
out_dir: runs/wpn-cc
model:
  distance: continuous
  offset: continuous
