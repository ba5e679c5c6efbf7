#!/usr/bin/python3
"""Update-speed comparison: the libtorch `sac`/`baseline` learner (bench_sac_update) against the
same networks and update rule in PyTorch-Python, same thread count, measured in one run.

Run with Debian's interpreter (it sees python3-torch):
    /usr/bin/python3 benchmarks/compare_update_speed.py --cpp build/benchmarks/bench_sac_update --threads 2
Prints one JSON line per measurement and a table of medians and the C++/Python ratio.

Both sides run under the same glibc malloc settings (--malloc): by default the ones `evalharness`
applies to itself (common/allocator.h), given to both processes through glibc's MALLOC_*_
variables, which glibc reads only at start-up: so the script re-executes itself once with them.
"""
import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import time

import torch
import torch.nn as nn
import torch.nn.functional as F

LATENT, HIDDEN, FILTERS, CONV_LAYERS = 50, 1024, 32, 4
TRANS_LAYERS, TRANS_HIDDEN, REWARD_LAYERS, REWARD_HIDDEN = 6, 128, 3, 512
LR, ALPHA_LR, TAU, ENC_TAU, GAMMA = 1e-3, 1e-4, 0.005, 0.005, 0.99
LOG_STD_MIN, LOG_STD_MAX = -10.0, 2.0


def mlp(inp, hidden, out, layers):
    mods, width = [], inp
    for _ in range(layers - 1):
        mods += [nn.Linear(width, hidden), nn.ReLU()]
        width = hidden
    mods.append(nn.Linear(width, out))
    return nn.Sequential(*mods)


class Encoder(nn.Module):
    """agents/learners/sac/sac_learner.cc EncoderImpl: conv stack -> linear -> layer norm -> tanh."""

    def __init__(self, channels=9, size=84):
        super().__init__()
        mods, inp = [], channels
        for i in range(CONV_LAYERS):
            mods += [nn.Conv2d(inp, FILTERS, 3, stride=2 if i == 0 else 1), nn.ReLU()]
            inp = FILTERS
        mods.append(nn.Flatten())
        self.trunk = nn.Sequential(*mods)
        side = (size - 3) // 2 + 1 - 2 * (CONV_LAYERS - 1)
        self.fc = nn.Linear(FILTERS * side * side, LATENT)
        self.norm = nn.LayerNorm(LATENT)

    def forward(self, x):
        return torch.tanh(self.norm(self.fc(self.trunk(x.float() / 255.0))))


class Learner:
    """agents/learners/sac/sac_learner.cc Learner::Update, line for line."""

    def __init__(self, action_dim, baseline):
        a = action_dim
        self.encoder, self.target_encoder = Encoder(), Encoder()
        self.actor = mlp(LATENT, HIDDEN, 2 * a, 3)
        self.q1, self.q2 = mlp(LATENT + a, HIDDEN, 1, 3), mlp(LATENT + a, HIDDEN, 1, 3)
        self.q1_t, self.q2_t = mlp(LATENT + a, HIDDEN, 1, 3), mlp(LATENT + a, HIDDEN, 1, 3)
        for t, s in ((self.target_encoder, self.encoder), (self.q1_t, self.q1), (self.q2_t, self.q2)):
            t.load_state_dict(s.state_dict())
            for p in t.parameters():
                p.requires_grad_(False)
        self.baseline = baseline
        params = list(self.encoder.parameters()) + list(self.q1.parameters()) + list(self.q2.parameters())
        if baseline:
            self.transition = mlp(LATENT + a, TRANS_HIDDEN, LATENT, TRANS_LAYERS)
            self.reward = mlp(LATENT, REWARD_HIDDEN, 1, REWARD_LAYERS)
            # The heads' own step: one Adam over the encoder, one over the heads.
            self.aux_encoder_opt = torch.optim.Adam(self.encoder.parameters(), lr=LR, betas=(0.9, 0.999))
            self.heads_opt = torch.optim.Adam(
                list(self.transition.parameters()) + list(self.reward.parameters()), lr=LR, betas=(0.9, 0.999))
        self.log_alpha = torch.tensor([math.log(0.1)], requires_grad=True)
        self.target_entropy = -float(a)
        self.critic_opt = torch.optim.Adam(params, lr=LR, betas=(0.9, 0.999))
        self.actor_opt = torch.optim.Adam(self.actor.parameters(), lr=LR, betas=(0.9, 0.999))
        self.alpha_opt = torch.optim.Adam([self.log_alpha], lr=ALPHA_LR, betas=(0.5, 0.999))
        self.steps = 0

    def sample(self, latent):
        mu, log_std = self.actor(latent).chunk(2, -1)
        log_std = torch.tanh(log_std)
        log_std = LOG_STD_MIN + 0.5 * (LOG_STD_MAX - LOG_STD_MIN) * (log_std + 1)
        eps = torch.randn_like(mu)
        pre = mu + eps * log_std.exp()
        log_prob = (-0.5 * eps.pow(2) - log_std).sum(-1, keepdim=True) - 0.5 * math.log(2 * math.pi) * mu.shape[-1]
        log_prob = log_prob - (2.0 * (math.log(2.0) - pre - F.softplus(-2.0 * pre))).sum(-1, keepdim=True)
        return torch.tanh(pre), log_prob

    def update(self, obs, action, reward, discount, next_obs):
        with torch.no_grad():
            next_action, next_lp = self.sample(self.encoder(next_obs))
            sa = torch.cat([self.target_encoder(next_obs), next_action], -1)
            v = torch.min(self.q1_t(sa), self.q2_t(sa)) - self.log_alpha.exp() * next_lp
            target = reward + discount * v
        latent = self.encoder(obs)
        sa = torch.cat([latent, action], -1)
        loss = F.mse_loss(self.q1(sa), target) + F.mse_loss(self.q2(sa), target)
        loss.item()
        self.critic_opt.zero_grad()
        loss.backward()
        self.critic_opt.step()
        if self.baseline:
            latent = self.encoder(obs)
            sa = torch.cat([latent, action], -1)
            aux = torch.zeros(())
            next_latent = self.encoder(next_obs)
            pred = self.transition(sa)
            tl = F.mse_loss(pred, next_latent.detach())
            tl.item()
            aux = aux + tl
            rl = F.mse_loss(self.reward(pred), reward)
            rl.item()
            aux = aux + rl
            self.aux_encoder_opt.zero_grad()
            self.heads_opt.zero_grad()
            aux.backward()
            self.aux_encoder_opt.step()
            self.heads_opt.step()
        self.steps += 1
        if self.steps % 2 == 0:
            latent = self.encoder(obs).detach()
            act, lp = self.sample(latent)
            sa = torch.cat([latent, act], -1)
            actor_loss = (self.log_alpha.exp().detach() * lp - torch.min(self.q1(sa), self.q2(sa))).mean()
            self.actor_opt.zero_grad()
            actor_loss.backward()
            self.actor_opt.step()
            actor_loss.item()
            alpha_loss = (self.log_alpha.exp() * (-lp - self.target_entropy).detach()).mean()
            self.alpha_opt.zero_grad()
            alpha_loss.backward()
            self.alpha_opt.step()
            alpha_loss.item()
        if self.steps % 2 == 0:
            with torch.no_grad():
                for t, s, tau in ((self.q1_t, self.q1, TAU), (self.q2_t, self.q2, TAU),
                                  (self.target_encoder, self.encoder, ENC_TAU)):
                    for pt, ps in zip(t.parameters(), s.parameters()):
                        pt.mul_(1 - tau).add_(ps, alpha=tau)


def time_python(flavour, threads, batch, pairs, warmup, action_dim):
    torch.set_num_threads(threads)
    torch.manual_seed(0)
    learner = Learner(action_dim, flavour == "baseline")
    obs = torch.randint(0, 256, (batch, 9, 84, 84), dtype=torch.uint8)
    next_obs = torch.randint(0, 256, (batch, 9, 84, 84), dtype=torch.uint8)
    action = torch.rand(batch, action_dim) * 2 - 1
    reward = torch.rand(batch, 1)
    discount = torch.full((batch, 1), 0.99)
    ms, cpu_ms = [], []
    for i in range(warmup + pairs):
        t0, c0 = time.perf_counter(), time.process_time()
        learner.update(obs, action, reward, discount, next_obs)
        learner.update(obs, action, reward, discount, next_obs)
        t1, c1 = time.perf_counter(), time.process_time()
        if i >= warmup:
            ms.append((t1 - t0) * 1000 / 2)
            cpu_ms.append((c1 - c0) * 1000 / 2)
    return {"impl": "pytorch-python", "flavour": flavour, "threads": threads, "batch": batch,
            "median_ms": round(statistics.median(ms), 2), "min_ms": round(min(ms), 2),
            "median_cpu_ms": round(statistics.median(cpu_ms), 2), "pairs": pairs}


def run_cpp(args, flavour):
    out = subprocess.run([args.cpp, "--flavour", flavour, "--threads", str(args.threads),
                          "--batch", str(args.batch), "--pairs", str(args.pairs),
                          "--warmup", str(args.warmup), "--action-dim", str(args.action_dim)],
                         check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


# The values of common/allocator.h (kMmapThresholdBytes, kTrimThresholdBytes, kTopPadBytes).
EVALHARNESS_MALLOC = {"MALLOC_MMAP_THRESHOLD_": str(256 << 20),
                      "MALLOC_TRIM_THRESHOLD_": str(1 << 30),
                      "MALLOC_TOP_PAD_": str(64 << 20)}
MALLOC_VARS = tuple(EVALHARNESS_MALLOC) + ("MALLOC_MMAP_MAX_",)
REEXEC_MARK = "EH_COMPARE_MALLOC"
# common/allocator.h's kMallocChoiceVariable: "glibc" makes the C++ bench keep glibc's defaults.
MALLOC_CHOICE_VAR = "EVALHARNESS_MALLOC"


def ensure_malloc_settings(choice):
    """Re-executes this script once so that it and the C++ binary start under `choice`."""
    if os.environ.get(REEXEC_MARK) == choice:
        return
    env = {k: v for k, v in os.environ.items()
           if k not in MALLOC_VARS and k != MALLOC_CHOICE_VAR}
    if choice == "evalharness":
        env.update(EVALHARNESS_MALLOC)
    else:
        # The C++ bench applies evalharness's settings itself unless told to keep glibc's.
        env[MALLOC_CHOICE_VAR] = "glibc"
    env[REEXEC_MARK] = choice
    sys.stdout.flush()
    os.execve(sys.executable, [sys.executable] + sys.argv, env)


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--cpp", required=True, help="path to the bench_sac_update binary")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--batch", type=int, default=128)
    ap.add_argument("--pairs", type=int, default=10)
    ap.add_argument("--warmup", type=int, default=2)
    ap.add_argument("--action-dim", type=int, default=6)
    ap.add_argument("--rounds", type=int, default=1,
                    help="alternate C++ and Python this many times per agent; the ratio is the "
                         "median of the per-round ratios, so slow drifts in machine load cancel")
    ap.add_argument("--malloc", choices=("evalharness", "glibc-default"), default="evalharness",
                    help="glibc malloc settings for both sides: evalharness's own (default) or "
                         "glibc's defaults (what earlier figures in docs/agents.md used)")
    args = ap.parse_args()
    ensure_malloc_settings(args.malloc)
    rows = []
    for flavour in ("sac", "baseline"):
        for r in range(args.rounds):
            # Alternate which side goes first, so neither always meets the same load.
            first_cpp = r % 2 == 0
            if first_cpp:
                cpp = run_cpp(args, flavour)
            py = time_python(flavour, args.threads, args.batch, args.pairs, args.warmup,
                             args.action_dim)
            if not first_cpp:
                cpp = run_cpp(args, flavour)
            print(json.dumps(dict(cpp, round=r)), flush=True)
            print(json.dumps(dict(py, round=r)), flush=True)
            rows.append((flavour, r, cpp, py))
    print(f"\ntorch {torch.__version__}, {args.threads} thread(s), batch {args.batch}, 9x84x84, "
          f"action dim {args.action_dim}, median of {args.pairs} update pairs per round, "
          f"malloc {args.malloc}")
    print("(wall: elapsed time; cpu: process CPU time, which other users' load inflates less)")
    print(f"{'agent':<10} {'round':>5} {'C++ wall':>9} {'Py wall':>9} {'ratio':>6} "
          f"{'C++ cpu':>9} {'Py cpu':>9} {'ratio':>6}")
    for flavour, r, c, p in rows:
        print(f"{flavour:<10} {r:>5} {c['median_ms']:>9.1f} {p['median_ms']:>9.1f} "
              f"{c['median_ms'] / p['median_ms']:>6.3f} {c['median_cpu_ms']:>9.1f} "
              f"{p['median_cpu_ms']:>9.1f} {c['median_cpu_ms'] / p['median_cpu_ms']:>6.3f}")
    for flavour in ("sac", "baseline"):
        mine = [(c, p) for f, _, c, p in rows if f == flavour]
        wall = statistics.median(c["median_ms"] / p["median_ms"] for c, p in mine)
        cpu = statistics.median(c["median_cpu_ms"] / p["median_cpu_ms"] for c, p in mine)
        print(f"{flavour:<10} median ratio over {len(mine)} round(s): wall {wall:.3f}, cpu {cpu:.3f}")


if __name__ == "__main__":
    main()
