# Paper-scale encoders: ResNet-18 RGB at 224 px and the DD-PPO ResNet-50 depth at 256 px, pretrained
# on the train scenes of data/standard with the simulator's labels (docs/pretrain.md). A SHORT
# schedule (4 panoramas a scene, 3 epochs): on a GPU it takes minutes; on a 2-core CPU hours.
# Run: waypoint-vln pretrain --config pretrain-paper  -> runs/pretrain-paper/{rgb,depth}.pt, the
# files base-ppo.yaml (wpn-*, hpn-*) points at.
name: pretrain-paper
data_dir: data/standard
out_dir: runs/pretrain-paper
seed: 0
model:
  encoder: resnet
  rgb_size: 224
  depth_size: 256
pretrain:
  poses_per_scene: 4
  label_rays: 16
  epochs: 3
  batch_frames: 32
  lr: 3.0e-04
  checkpoint_interval: 1
  device: auto
  torch_threads: 0
