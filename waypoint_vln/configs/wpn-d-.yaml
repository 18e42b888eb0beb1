# WPN D/- (paper Table 1; distance discrete, offset none), DD-PPO from scratch at paper scale (base-ppo.yaml).
# Launch: torchrun --nproc_per_node=<GPUs> --no-python waypoint-vln train --config wpn-d-
base: base-ppo.yaml
name: wpn-d-
out_dir: runs/wpn-d-
model:
  distance: discrete
  offset: none
