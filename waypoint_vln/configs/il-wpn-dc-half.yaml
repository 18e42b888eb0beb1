# WPN D/C by DAgger in 3 rounds x 5,400 episodes (half the train split) x 2 epochs: the 8,100
# gradient steps of il-wpn-dc-wide (3 x 3,600 x 3) on 1.5x the collected episodes, each seen in
# fewer epochs. The recipe of the shipped pkg:agents/wpn-dc-half.pt (docs/training.md, Measured).
# Run: waypoint-vln train --config il-wpn-dc-half
base: il-wpn-dc.yaml
name: il-wpn-dc-half
out_dir: runs/il-wpn-dc-half
train:
  eval_episodes: 100
  eval_interval: 2
il:
  iterations: 3
  episodes_per_iteration: 5400
  epochs_per_iteration: 2
