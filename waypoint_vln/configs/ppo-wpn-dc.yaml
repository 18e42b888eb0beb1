# WPN D/C: DD-PPO fine-tuning of the imitation-learned agent at CPU scale, the paper's training
# method after IL: its reward and PPO hyperparameters (the `ppo` defaults, docs/design.md section
# 3.5), early stopping by val_unseen SPL (the best of the periodic evaluations is kept as best.pt).
# The model is the IL recipe's (il-wpn-dc.yaml: compact frozen encoders, 48 px); the weights start
# from the shipped IL agent. 8 envs in one process, 2,000 updates of 16 steps (256k env steps).
# The fine-tuned agent ships beside the IL one as `wpn-dc-ppo.pt` (docs/training.md: at this scale
# fine-tuning lowers SR and SPL, so `wpn-dc.pt` stays the IL agent).
# Run: waypoint-vln train --config ppo-wpn-dc   (docs/training.md, "IL then DD-PPO fine-tuning")
base: il-wpn-dc.yaml
name: ppo-wpn-dc
out_dir: runs/ppo-wpn-dc
env:
  frames_after_stop: false   # PPO never reads the observation a STOP returns: skip its panorama
train:
  algorithm: ppo
  init_checkpoint: pkg:agents/wpn-dc.pt
  eval_episodes: 100
  eval_interval: 250
  checkpoint_interval: 50
ppo:
  num_updates: 2000
