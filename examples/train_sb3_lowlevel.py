"""Train Stable-Baselines3's PPO on `waypoint_vln/LowLevelNav-v0` (VLN-CE's four actions).

An interoperability example, not a paper result: the project's own DD-PPO (`waypoint-vln train`)
trains the waypoint models. Needs the dev extra (`pip install "waypoint-vln[dev]"` or the
Makefile's `requirements.lock`, which pins stable-baselines3) and a benchmark:

    waypoint-vln data generate --profile tiny --out data
    python examples/train_sb3_lowlevel.py --data data --timesteps 2048 --out sb3_lowlevel.zip

SB3's `MultiInputPolicy` reads every observation key but `prev_frame` (a `Discrete(13, start=-1)`
that SB3 cannot one-hot; `prev_action` carries the same frame as sin / cos): `FilterObservation`
drops it. The 12-frame RGB / depth stacks are 4-D boxes, so SB3 flattens them into its MLP.
"""

from __future__ import annotations

import argparse

import gymnasium
from gymnasium.wrappers import FilterObservation
from stable_baselines3 import PPO

import waypoint_vln.env  # noqa: F401  (registers the gymnasium ids)
from waypoint_vln.env.registration import LOWLEVEL_NAV_ID


def make_env(data_dir: str, split: str, image_size: int, max_steps: int) -> gymnasium.Env:
    """LowLevelNav-v0 over `data_dir/split` with square images of `image_size` px, without `prev_frame`."""
    env = gymnasium.make(LOWLEVEL_NAV_ID, data_dir=data_dir, split=split,
                         rgb_size=image_size, depth_size=image_size, max_lowlevel_steps=max_steps)
    return FilterObservation(env, [key for key in env.observation_space.spaces if key != "prev_frame"])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", required=True, help="benchmark folder (waypoint-vln data generate --out)")
    parser.add_argument("--split", default="train")
    parser.add_argument("--timesteps", type=int, default=2048, help="environment steps to train for")
    parser.add_argument("--image-size", type=int, default=32, help="RGB / depth frame side (pixels)")
    parser.add_argument("--max-steps", type=int, default=200, help="low-level actions per episode before truncation")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default="sb3_lowlevel.zip", help="where to save the trained model")
    args = parser.parse_args()

    env = make_env(args.data, args.split, args.image_size, args.max_steps)
    model = PPO("MultiInputPolicy", env, n_steps=256, batch_size=64, seed=args.seed, device="cpu", verbose=1)
    model.learn(total_timesteps=args.timesteps)
    model.save(args.out)
    print(f"saved {args.out} after {model.num_timesteps} steps")


if __name__ == "__main__":
    main()
