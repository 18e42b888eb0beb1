# WPN D/C by DAgger on a wider schedule than il-wpn-dc's shipped agent: 3 rounds x 3,600 episodes x
# 3 epochs (a third of the train split per round, fewer epochs over each round's data) against
# 3 x 1,200 x 6. The recipe of the shipped pkg:agents/wpn-dc-wide.pt (docs/training.md, Measured).
# Run: waypoint-vln train --config il-wpn-dc-wide
base: il-wpn-dc.yaml
name: il-wpn-dc-wide
out_dir: runs/il-wpn-dc-wide
train:
  eval_episodes: 100
  eval_interval: 3
il:
  iterations: 3
  episodes_per_iteration: 3600
  epochs_per_iteration: 3
