# A small WPN (D/C) trained by imitation learning (DAgger) on the `tiny` benchmark: a few minutes on 2 cores.
name: demo
data_dir: demo_out/data
out_dir: demo_out/train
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
  hidden_size: 64
  instruction_hidden_size: 32
  attention_size: 32
  rgb_feature_size: 32
  depth_feature_size: 16
  summary_size: 32
  context_size: 32
train:
  algorithm: il
  num_envs: 4
  eval_split: val_unseen
  eval_interval: 25
  checkpoint_interval: 25
il:
  mode: dagger
  iterations: 3
  epochs_per_iteration: 25
  beta: 1.0
  beta_decay: 0.5
  batch_episodes: 4
  lr: 0.002
