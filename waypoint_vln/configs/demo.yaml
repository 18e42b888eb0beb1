# A small WPN (D/C) trained by imitation learning (DAgger) on the `tiny` benchmark: a few minutes on
# 2 cores (`make demo`). The IL recipe (base-il.yaml) with a smaller model and schedule.
base: base-il.yaml
name: demo
data_dir: demo_out/data
out_dir: demo_out/train
model:
  distance: discrete
  offset: continuous
  hidden_size: 64
  instruction_hidden_size: 32
  attention_size: 32
  rgb_feature_size: 32
  depth_feature_size: 16
  summary_size: 32
  context_size: 32
train:
  num_envs: 4
  eval_episodes: 0
  eval_interval: 25
  checkpoint_interval: 25
  device: cpu
il:
  iterations: 3
  episodes_per_iteration: 0
  epochs_per_iteration: 25
  batch_episodes: 4
  lr: 0.002
