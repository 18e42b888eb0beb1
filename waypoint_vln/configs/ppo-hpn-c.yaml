# HPN -/C: DD-PPO fine-tuning of the imitation-learned agent at CPU scale, as ppo-wpn-dc.yaml
# (the paper's reward, PPO hyperparameters and early stopping by val_unseen SPL), from the shipped
# IL agent. Run: waypoint-vln train --config ppo-hpn-c
base: ppo-wpn-dc.yaml
name: ppo-hpn-c
out_dir: runs/ppo-hpn-c
train:
  init_checkpoint: pkg:agents/hpn-c.pt
model:
  distance: none
  offset: continuous
