# HPN -/C by imitation learning (DAgger from the waypoint expert) at CPU scale (base-il.yaml).
# Run: waypoint-vln train --config il-hpn-c  (then: waypoint-vln eval --checkpoint
# runs/il-hpn-c/best.pt --navigator cn --data data/standard --split val_unseen)
base: base-il.yaml
name: il-hpn-c
out_dir: runs/il-hpn-c
model:
  distance: none
  offset: continuous
