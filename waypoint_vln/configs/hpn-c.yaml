# HPN -/C (paper Table 1; distance none, offset continuous), DD-PPO from scratch at paper scale (base-ppo.yaml).
# Launch: torchrun --nproc_per_node=<GPUs> --no-python waypoint-vln train --config hpn-c
base: base-ppo.yaml
name: hpn-c
out_dir: runs/hpn-c
model:
  distance: none
  offset: continuous
