#!/usr/bin/env python3
"""stable-baselines3 reference for pam's PPO (issue 17), on the tasks pam's learner also runs.

Usage:
  python3 benches/ppo_sb3.py pendulum SEED STEPS
      SB3's PPO with its default hyperparameters on gymnasium's Pendulum-v1 for STEPS steps
      (one environment); prints one JSON line: every finished episode's return and the step
      it ended at, and the seconds taken.
  python3 benches/ppo_sb3.py speed UPDATES THREADS
      SB3's PPO with the thesis's Table 4.1 (ppo2's settings: 1 x 512 tanh networks apart,
      4096 steps, batches of 512, 32 epochs, clip 0.4 for the ratio and the value, vf_coef
      0.66023, ent_coef 0.001, gamma 0.9999, lambda 0.98438, lr 1e-3 falling linearly,
      max_grad_norm 0.05) on a free environment of 36 observations and 8 actions (each
      episode 100 steps of a constant observation 0.5 and a reward of minus the squared
      action: pam::rl::envs::FreeStep); one untimed update, then UPDATES timed ones on
      THREADS torch threads; prints `steps_per_s X`.

Installed locally for the comparison (not in CI): pip install stable-baselines3 gymnasium.
"""
import json
import sys
import time

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.monitor import Monitor


class FreeStep(gym.Env):
    def __init__(self, obs=36, act=8):
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (obs,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (act,), np.float32)
        self.o = np.full(obs, 0.5, np.float32)
        self.t = 0

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return self.o.copy(), {}

    def step(self, a):
        self.t += 1
        return self.o.copy(), -float(np.sum(np.square(a))), False, self.t >= 100, {}


def pendulum(seed, steps):
    torch.set_num_threads(1)
    env = Monitor(gym.make("Pendulum-v1"))
    model = PPO("MlpPolicy", env, seed=seed, device="cpu", verbose=0)
    t = time.perf_counter()
    model.learn(total_timesteps=steps)
    secs = time.perf_counter() - t
    ends = np.cumsum(env.get_episode_lengths()).tolist()
    print(json.dumps({"returns": env.get_episode_rewards(), "ends": ends, "seconds": secs}))


def speed(updates, threads):
    torch.set_num_threads(threads)
    n = 4096
    model = PPO(
        "MlpPolicy",
        FreeStep(),
        n_steps=n,
        batch_size=n // 8,
        n_epochs=32,
        gamma=0.9999,
        gae_lambda=0.98438,
        clip_range=0.4,
        clip_range_vf=0.4,
        ent_coef=0.001,
        vf_coef=0.66023,
        max_grad_norm=0.05,
        learning_rate=lambda f: 1e-3 * f,
        policy_kwargs=dict(net_arch=dict(pi=[512], vf=[512]), activation_fn=torch.nn.Tanh),
        device="cpu",
        seed=1,
        verbose=0,
    )
    model.learn(total_timesteps=n)
    t = time.perf_counter()
    model.learn(total_timesteps=updates * n, reset_num_timesteps=False)
    secs = time.perf_counter() - t
    print(f"steps_per_s {updates * n / secs:.1f}", flush=True)


def main():
    if len(sys.argv) != 4 or sys.argv[1] not in ("pendulum", "speed"):
        sys.exit(__doc__)
    if sys.argv[1] == "pendulum":
        pendulum(int(sys.argv[2]), int(sys.argv[3]))
    else:
        speed(int(sys.argv[2]), int(sys.argv[3]))


if __name__ == "__main__":
    main()
