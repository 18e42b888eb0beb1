# HPN -/- (paper Table 1; distance none, offset none), DD-PPO from scratch at paper scale (base-ppo.yaml).
# Launch: torchrun --nproc_per_node=<GPUs> --no-python waypoint-vln train --config hpn--
base: base-ppo.yaml
name: hpn--
out_dir: runs/hpn--
model:
  distance: none
  offset: none
