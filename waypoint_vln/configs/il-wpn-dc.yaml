# WPN D/C by imitation learning (DAgger from the waypoint expert) at CPU scale (base-il.yaml).
# Run: waypoint-vln train --config il-wpn-dc  (then: waypoint-vln eval --checkpoint
# runs/il-wpn-dc/best.pt --navigator cn --data data/standard --split val_unseen)
base: base-il.yaml
name: il-wpn-dc
out_dir: runs/il-wpn-dc
model:
  distance: discrete
  offset: continuous
