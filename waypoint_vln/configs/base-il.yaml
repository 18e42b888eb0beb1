# Base of the imitation-learning recipes (il-wpn-dc, il-hpn-c, demo): DAgger from the waypoint
# expert at CPU scale, compact pretrained frozen encoders, 48 px frames (declared once, under model), on
# data/standard: 4 rounds of 2000 episodes, 2 epochs each. The recipe behind the IL results in
# docs/training.md. Each recipe is an overlay (`base: base-il.yaml`) that sets its name, out_dir
# and action space.
data_dir: data/standard
seed: 0
env:
  navigator: cn
  allow_sliding: false
model:
  encoder: compact
  rgb_size: 48
  depth_size: 48
  # the compact encoders shipped with the package, pretrained on standard's train scenes
  # (configs/pretrain/pretrain-compact.yaml; checkpoints/encoders/ in a clone), frozen
  rgb_weights: pkg:encoders/compact-rgb.pt
  depth_weights: pkg:encoders/compact-depth.pt
  freeze_encoders: true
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
