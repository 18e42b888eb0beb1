# Compact CPU encoders (48 px; the shape of base-il.yaml's model) pretrained on the train scenes of
# data/standard: 61 scenes x 160 panoramas x 12 frames = 117,120 labelled frames, 30 epochs
# (25 min measured on 2 busy cores, one torch thread, 1.4 GB of frames in memory). Run: waypoint-vln pretrain --config pretrain-compact
# The shipped pkg:encoders/compact-{rgb,depth}.pt (checkpoints/encoders/ in a clone) came from it.
name: pretrain-compact
data_dir: data/standard
out_dir: runs/pretrain-compact
seed: 0
model:
  encoder: compact
  rgb_size: 48
  depth_size: 48
  compact_channels: [16, 32]
  compact_patch: 4
pretrain:
  poses_per_scene: 160
  label_rays: 16
  epochs: 30
  batch_frames: 128
  lr: 2.0e-03
  checkpoint_interval: 1
  device: cpu
  torch_threads: 1
