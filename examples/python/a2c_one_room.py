#!/usr/bin/env python3
"""A small PyTorch A2C agent trained on one iTHOR room with objnav's vector environment.

    pip install torch            # not needed by objnav itself
    python examples/python/a2c_one_room.py [--scene FloorPlan402] [--updates 3000]

The policy is an MLP over the observation objnav gives every agent: the 7 x 7 semantic map
(fractions of each cell covered by each object type), the per-cell depth, the object context
(which types are visible, where, how large) and the target (a one-hot of its index). Rewards
are r_bin (+5 on a successful Done, -0.01 per step); episodes are capped at 30 actions, as the
reference trains. It prints the training success rate every --report-every episodes: it starts
near the random policy's and rises as the agent learns to look for the target and call Done
when it is in view.
"""

import argparse
import time

import numpy as np
import torch
import torch.nn as nn

import objnav


def features(obs):
    """One flat float vector per environment."""
    b = obs["semantic"].shape[0]
    sem = torch.from_numpy(obs["semantic"]).float().div_(255.0).reshape(b, -1)
    depth = torch.from_numpy(obs["depth"]).reshape(b, -1) * 0.2
    ctx = torch.from_numpy(obs["context"]).reshape(b, -1)
    return sem, depth, ctx, torch.from_numpy(obs["target_id"])


class Policy(nn.Module):
    def __init__(self, obs_dim, targets, hidden=256):
        super().__init__()
        self.target = nn.Embedding(targets, 64)
        self.body = nn.Sequential(
            nn.Linear(obs_dim + 64, hidden), nn.ReLU(), nn.Linear(hidden, hidden), nn.ReLU()
        )
        self.pi = nn.Linear(hidden, len(objnav.ACTIONS))
        self.v = nn.Linear(hidden, 1)

    def forward(self, obs):
        sem, depth, ctx, target = features(obs)
        h = self.body(torch.cat([sem, depth, ctx, self.target(target)], dim=1))
        return self.pi(h), self.v(h).squeeze(1)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scene", default="FloorPlan402", help="the room to train in")
    p.add_argument("--envs", type=int, default=16)
    p.add_argument("--rollout", type=int, default=8, help="steps per update")
    p.add_argument("--updates", type=int, default=3000)
    p.add_argument("--lr", type=float, default=7e-4)
    p.add_argument("--gamma", type=float, default=0.99)
    p.add_argument("--entropy", type=float, default=0.01)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--resolution", type=int, default=128)
    p.add_argument("--report-every", type=int, default=2000, help="episodes per printed line")
    args = p.parse_args()
    torch.manual_seed(args.seed)
    torch.set_num_threads(1)

    envs = objnav.make_vec(
        scenes=[args.scene], part="train", num_envs=args.envs, reward="binary",
        seed=args.seed, resolution=args.resolution,
    )
    obs, _ = envs.reset(seed=args.seed)
    sem, depth, ctx, _ = features(obs)
    model = Policy(sem.shape[1] + depth.shape[1] + ctx.shape[1], 124)
    opt = torch.optim.Adam(model.parameters(), lr=args.lr)

    window, episodes, t0 = [], 0, time.time()
    print(f"A2C on {args.scene}: {args.envs} environments, rollouts of {args.rollout} steps")
    print(f"{'episodes':>9} {'success':>8} {'mean length':>12} {'seconds':>8}")
    for _ in range(args.updates):
        logps, values, rewards, masks, entropies = [], [], [], [], []
        for _ in range(args.rollout):
            logits, value = model(obs)
            dist = torch.distributions.Categorical(logits=logits)
            action = dist.sample()
            obs, reward, terminated, truncated, info = envs.step(action.numpy())
            logps.append(dist.log_prob(action))
            values.append(value)
            entropies.append(dist.entropy())
            rewards.append(torch.from_numpy(reward))
            masks.append(torch.from_numpy(~(terminated | truncated)).float())
            if "final_info" in info:
                ended = info["_final_info"]
                for s, n in zip(info["final_info"]["success"][ended],
                                info["final_info"]["length"][ended]):
                    window.append((bool(s), int(n)))
        with torch.no_grad():
            _, ret = model(obs)
        returns = []
        for r, m in zip(reversed(rewards), reversed(masks)):
            ret = r + args.gamma * ret * m
            returns.append(ret)
        returns = torch.stack(returns[::-1])
        values, logps = torch.stack(values), torch.stack(logps)
        adv = returns - values
        loss = (-(logps * adv.detach()).mean() + 0.5 * adv.pow(2).mean()
                - args.entropy * torch.stack(entropies).mean())
        opt.zero_grad()
        loss.backward()
        nn.utils.clip_grad_norm_(model.parameters(), 0.5)
        opt.step()
        while len(window) >= args.report_every:
            chunk, window = window[: args.report_every], window[args.report_every:]
            episodes += len(chunk)
            sr = np.mean([s for s, _ in chunk])
            length = np.mean([n for _, n in chunk])
            print(f"{episodes:>9} {100 * sr:>7.1f}% {length:>12.1f} {time.time() - t0:>8.0f}",
                  flush=True)


if __name__ == "__main__":
    main()
