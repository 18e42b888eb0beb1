# WPN D/C by imitation learning (DAgger from the waypoint expert) at CPU scale: compact
# trainable encoders, 48 px frames. The recipe behind the IL results in docs/training.md.
# Run: waypoint-vln train --config configs/il-wpn-dc.yaml  (then: waypoint-vln eval --checkpoint
# runs/il-wpn-dc/best.pt --navigator cn --data data/standard --split val_unseen)
name: il-wpn-dc
data_dir: data/standard
out_dir: runs/il-wpn-dc
seed: 0
env:
  navigator: cn
  allow_sliding: false
  rgb_size: 48
  depth_size: 48
model:
  distance: discrete
  offset: continuous
  encoder: compact
  rgb_size: 48
  depth_size: 48
train:
  algorithm: il
  num_envs: 8
  split: train
  eval_split: val_unseen
  eval_episodes: 200
  eval_interval: 2
  checkpoint_interval: 1
  device: auto
il:
  mode: dagger
  iterations: 4
  episodes_per_iteration: 2000
  epochs_per_iteration: 2
  beta: 1.0
  beta_decay: 0.5
  batch_episodes: 8
  lr: 1.0e-03
  max_grad_norm: 1.0
  max_steps: 200
