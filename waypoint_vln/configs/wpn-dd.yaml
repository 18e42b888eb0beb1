# WPN D/D (paper Table 1; distance discrete, offset discrete), DD-PPO from scratch at paper scale (base-ppo.yaml).
# Launch: torchrun --nproc_per_node=<GPUs> --no-python waypoint-vln train --config wpn-dd
base: base-ppo.yaml
name: wpn-dd
out_dir: runs/wpn-dd
model:
  distance: discrete
  offset: discrete
