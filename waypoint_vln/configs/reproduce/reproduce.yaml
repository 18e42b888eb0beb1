# The experiments of docs/results.md: `waypoint-vln reproduce` (or `make reproduce`) evaluates every
# agent below on `standard`'s val_seen and val_unseen with the evaluator of `waypoint-vln eval`
# (sliding on, locobot-movebase motion model, RRT* for T) and rewrites docs/results.md.
# Format: waypoint_vln/reproduce/manifest.py. Checkpoints `pkg:agents/NAME.pt` are the shipped
# agents (waypoint_vln/resources/agents/, `checkpoints/agents/` in a clone); an entry whose file is
# missing shows as "not trained" in the tables.
data: data/standard
splits: [val_seen, val_unseen]
workers: 2
robot: locobot-movebase
rrt_iterations: 1500
agents:
  # Table 1: the paper's six action spaces, continuous navigator
  - {variant: wpn-cc, checkpoint: pkg:agents/wpn-cc.pt, navigator: cn, seed: 0}
  - {variant: wpn-dc, checkpoint: pkg:agents/wpn-dc.pt, navigator: cn, seed: 0}
  - {variant: wpn-dd, checkpoint: pkg:agents/wpn-dd.pt, navigator: cn, seed: 0}
  - {variant: wpn-d-, checkpoint: pkg:agents/wpn-d-.pt, navigator: cn, seed: 0}
  - {variant: hpn-c, checkpoint: pkg:agents/hpn-c.pt, navigator: cn, seed: 0}
  - {variant: hpn--, checkpoint: pkg:agents/hpn--.pt, navigator: cn, seed: 0}
  # seed spread: WPN D/C trained a second time with another seed
  - {variant: wpn-dc, checkpoint: pkg:agents/wpn-dc-seed1.pt, navigator: cn, seed: 1}
  # Table 2: the same WPN D/C and WPN C/C checkpoints with the discrete navigator
  - {variant: wpn-dc, checkpoint: pkg:agents/wpn-dc.pt, navigator: dn, seed: 0}
  - {variant: wpn-cc, checkpoint: pkg:agents/wpn-cc.pt, navigator: dn, seed: 0}
  # Table 3: the low-level baselines of VLN-CE, cross-modal attention (CMA) and sequence-to-sequence
  - {variant: cma, checkpoint: pkg:agents/cma.pt, navigator: lowlevel, seed: 0}
  - {variant: seq2seq, checkpoint: pkg:agents/seq2seq.pt, navigator: lowlevel, seed: 0}
  # DD-PPO fine-tuning (ppo-wpn-dc.yaml, ppo-hpn-c.yaml) from the shipped IL agents above: compared
  # with them in "What PPO fine-tuning adds over IL" (the entries above stay the IL agents)
  - {variant: wpn-dc, checkpoint: pkg:agents/wpn-dc-ppo.pt, navigator: cn, seed: 0, trainer: ppo}
  - {variant: hpn-c, checkpoint: pkg:agents/hpn-c-ppo.pt, navigator: cn, seed: 0, trainer: ppo}
ablations:
  variant: wpn-dc
  navigator: cn
  seed: 0
  splits: [val_unseen]
  instructions: [padding, other-path]
# What limits WPN D/C: the same agent on 600 train episodes spread over all train scenes (without
# T / SCT), beside its val_seen / val_unseen rows: does it fit the data it was trained on?
fit:
  variant: wpn-dc
  navigator: cn
  seed: 0
  split: train
  episodes: 600
