"""Encoder pretraining in the simulator (`waypoint-vln pretrain`) and linear probes of encoders
(`waypoint-vln bench pretrain`); docs/pretrain.md."""
