# WPN D/C: DD-PPO fine-tuning of the imitation-learned agent at CPU scale, the paper's training
# method after IL: its reward and PPO hyperparameters (the `ppo` defaults, docs/design.md section
# 3.5), early stopping by val_unseen SPL (the best of the periodic evaluations is kept as best.pt).
# The model is the IL recipe's (il-wpn-dc.yaml: compact frozen encoders, 48 px); the weights start
# from the shipped IL agent. 8 envs in one process, 2,000 updates of 16 steps (256k env steps).
# `wpn-dc-il.pt` ships once a fine-tuned agent replaces `wpn-dc.pt`; until then `wpn-dc.pt` is the
# IL agent: --set train.init_checkpoint=pkg:agents/wpn-dc.pt (hpn-c likewise).
# Run: waypoint-vln train --config ppo-wpn-dc   (docs/training.md, "IL then DD-PPO fine-tuning")
base: il-wpn-dc.yaml
name: ppo-wpn-dc
out_dir: runs/ppo-wpn-dc
env:
  frames_after_stop: false   # PPO never reads the observation a STOP returns: skip its panorama
train:
  algorithm: ppo
  init_checkpoint: pkg:agents/wpn-dc-il.pt
  eval_episodes: 100
  eval_interval: 250
  checkpoint_interval: 50
ppo:
  num_updates: 2000
