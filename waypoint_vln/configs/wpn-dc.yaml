# WPN D/C (paper Table 1; distance discrete, offset continuous), DD-PPO from scratch at paper scale (base-ppo.yaml).
# Launch: torchrun --nproc_per_node=<GPUs> --no-python waypoint-vln train --config wpn-dc
base: base-ppo.yaml
name: wpn-dc
out_dir: runs/wpn-dc
model:
  distance: discrete
  offset: continuous
