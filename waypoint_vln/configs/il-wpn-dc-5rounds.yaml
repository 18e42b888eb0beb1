# WPN D/C by DAgger in 5 rounds x 2,160 episodes x 2 epochs: the 10,800 collected episodes and the
# 8,100 gradient steps of il-wpn-dc-wide (3 x 3,600 x 3), in more rounds, so more of the data is
# collected by the policy (beta 1, 0.5, 0.25, 0.125, 0.0625). The recipe of the shipped
# pkg:agents/wpn-dc-5rounds.pt (docs/training.md, Measured).
# Run: waypoint-vln train --config il-wpn-dc-5rounds
base: il-wpn-dc.yaml
name: il-wpn-dc-5rounds
out_dir: runs/il-wpn-dc-5rounds
train:
  eval_episodes: 100
  eval_interval: 2
il:
  iterations: 5
  episodes_per_iteration: 2160
  epochs_per_iteration: 2
