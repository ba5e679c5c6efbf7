#!/usr/bin/env python3
"""A small pixel SAC (Haarnoja et al. 2018, with the SAC-AE/DrQ-style conv encoder) in PyTorch,
served over the evalharness protocol. Continuous actions only.

    evalharness agents register torch-sac --family SAC --actions continuous \
        --command "/path/to/venv/bin/python clients/python/examples/torch_sac.py"

The interpreter must see the installed client (`pip install ./clients/python`, docs/python.md)
and PyTorch (a venv made with --system-site-packages sees Debian's python3-torch).

Settings come from the command line (--warmup 50 --batch 32 ...), then the run's agent config
(hello["config"]), over the defaults below. The cell's
augmentation is honoured for "crop" (random crop to size-16 while learning, centre crop to act)
and "shift" (pad 4 + random crop); others are applied as none.

Checkpoints (save/restore) hold the whole training state, the filled part of the replay buffer
included (up to 2 x buffer x C x H x W bytes of pixels), so an interrupted run resumes where
the checkpoint left it.
"""

import sys

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

from evalharness_client import serve_agent

# What save() writes and restore() accepts (the first version saved the networks only).
CHECKPOINT_FORMAT = "torch_sac/2"
BUFFERS = ("obs", "next_obs", "actions", "rewards", "discounts")

DEFAULTS = dict(batch=64, lr=3e-4, gamma=0.99, tau=0.01, warmup=1000, update_every=2,
                buffer=20000, feature_dim=50, hidden=256, init_alpha=0.1)


class Encoder(nn.Module):
    def __init__(self, channels, size, feature_dim):
        super().__init__()
        self.convs = nn.Sequential(nn.Conv2d(channels, 32, 3, 2), nn.ReLU(),
                                   nn.Conv2d(32, 32, 3, 1), nn.ReLU())
        with torch.no_grad():
            n = self.convs(torch.zeros(1, channels, size, size)).numel()
        self.head = nn.Sequential(nn.Linear(n, feature_dim), nn.LayerNorm(feature_dim))

    def forward(self, x):
        return torch.tanh(self.head(self.convs(x / 255.0).flatten(1)))


class Actor(nn.Module):
    def __init__(self, feature_dim, hidden, dim):
        super().__init__()
        self.net = nn.Sequential(nn.Linear(feature_dim, hidden), nn.ReLU(),
                                 nn.Linear(hidden, 2 * dim))

    def forward(self, h):
        mu, log_std = self.net(h).chunk(2, -1)
        return mu, log_std.clamp(-10, 2)


class Critic(nn.Module):
    def __init__(self, feature_dim, hidden, dim):
        super().__init__()
        self.q = nn.ModuleList([nn.Sequential(nn.Linear(feature_dim + dim, hidden), nn.ReLU(),
                                              nn.Linear(hidden, 1)) for _ in range(2)])

    def forward(self, h, a):
        x = torch.cat([h, a], -1)
        return self.q[0](x), self.q[1](x)


def squash(mu, log_std):
    eps = torch.randn_like(mu)
    u = mu + eps * log_std.exp()
    a = torch.tanh(u)
    logp = (-0.5 * eps.pow(2) - log_std - 0.5 * np.log(2 * np.pi)).sum(-1, keepdim=True)
    logp -= torch.log(1 - a.pow(2) + 1e-6).sum(-1, keepdim=True)
    return a, logp


class SAC:
    resumable = False  # learned state lives in this process only

    def __init__(self, hello):
        self.cfg = dict(DEFAULTS, **{k: v for k, v in hello.get("config", {}).items()
                                     if k in DEFAULTS})
        self.cfg.update(ARGS)
        spec = hello["action_spec"]
        if spec["type"] != "continuous":
            raise ValueError("torch_sac acts in continuous action spaces only")
        pixels = hello["observation_spec"]["pixels"]
        if not pixels:
            raise ValueError("torch_sac learns from pixels")
        torch.manual_seed(hello["seed"] % (2 ** 63))
        torch.set_num_threads(max(1, int(hello.get("threads", 1))))
        self.rng = np.random.default_rng(hello["seed"])
        self.run_key = hello.get("run_key", "")  # checkpoints of another run are refused
        self.low = np.asarray(spec["low"])
        self.high = np.asarray(spec["high"])
        self.dim = spec["shape"][0]
        c, h, w = pixels["shape"]
        self.aug = hello.get("augmentation", "none")
        self.size = h - 16 if self.aug == "crop" else h
        f, hid = self.cfg["feature_dim"], self.cfg["hidden"]
        self.encoder = Encoder(c, self.size, f)
        self.actor = Actor(f, hid, self.dim)
        self.critic = Critic(f, hid, self.dim)
        self.target_encoder = Encoder(c, self.size, f)
        self.target_critic = Critic(f, hid, self.dim)
        self.target_encoder.load_state_dict(self.encoder.state_dict())
        self.target_critic.load_state_dict(self.critic.state_dict())
        self.log_alpha = torch.tensor(np.log(self.cfg["init_alpha"]), requires_grad=True)
        lr = self.cfg["lr"]
        self.actor_opt = torch.optim.Adam(self.actor.parameters(), lr=lr)
        self.critic_opt = torch.optim.Adam(list(self.critic.parameters()) +
                                           list(self.encoder.parameters()), lr=lr)
        self.alpha_opt = torch.optim.Adam([self.log_alpha], lr=lr)
        n = self.cfg["buffer"]
        self.obs = np.zeros((n, c, h, w), np.uint8)
        self.next_obs = np.zeros((n, c, h, w), np.uint8)
        self.actions = np.zeros((n, self.dim), np.float32)
        self.rewards = np.zeros((n, 1), np.float32)
        self.discounts = np.zeros((n, 1), np.float32)
        self.count = 0
        self.steps = 0

    def _to_unit(self, a):
        return 2 * (a - self.low) / (self.high - self.low) - 1

    def _from_unit(self, u):
        return np.clip(self.low + (u + 1) * 0.5 * (self.high - self.low), self.low, self.high)

    def _view(self, x, train):
        if self.aug == "crop":
            if not train:
                return x[..., 8:8 + self.size, 8:8 + self.size]
            n = x.shape[0]
            i = torch.randint(0, 17, (n,))
            j = torch.randint(0, 17, (n,))
            return torch.stack([x[k, :, i[k]:i[k] + self.size, j[k]:j[k] + self.size]
                                for k in range(n)])
        if self.aug == "shift" and train:
            size = x.shape[-1]
            x = F.pad(x, (4, 4, 4, 4), mode="replicate")
            i, j = np.random.randint(0, 9, 2)
            return x[..., i:i + size, j:j + size]
        return x

    def act(self, obs, mode):
        if mode == "explore" and self.steps < self.cfg["warmup"]:
            return self.rng.uniform(self.low, self.high)
        with torch.no_grad():
            x = self._view(torch.as_tensor(obs.pixels[None]).float(), train=False)
            mu, log_std = self.actor(self.encoder(x))
            u = torch.tanh(mu) if mode == "eval" else squash(mu, log_std)[0]
        return self._from_unit(u[0].numpy().astype(np.float64))

    def observe(self, obs, action, reward, discount, last, next_obs):
        i = self.count % self.cfg["buffer"]
        self.obs[i] = obs.pixels
        self.next_obs[i] = next_obs.pixels
        self.actions[i] = self._to_unit(np.asarray(action))
        self.rewards[i] = reward
        self.discounts[i] = discount
        self.count += 1
        self.steps += 1
        if self.steps >= self.cfg["warmup"] and self.steps % self.cfg["update_every"] == 0:
            self.update()

    def update(self):
        n = min(self.count, self.cfg["buffer"])
        idx = self.rng.integers(0, n, self.cfg["batch"])
        obs = self._view(torch.as_tensor(self.obs[idx]).float(), True)
        nxt = self._view(torch.as_tensor(self.next_obs[idx]).float(), True)
        act = torch.as_tensor(self.actions[idx])
        rew = torch.as_tensor(self.rewards[idx])
        disc = torch.as_tensor(self.discounts[idx])
        alpha = self.log_alpha.exp().detach()
        with torch.no_grad():
            h2 = self.encoder(nxt)
            a2, logp2 = squash(*self.actor(h2))
            q1t, q2t = self.target_critic(self.target_encoder(nxt), a2)
            target = rew + self.cfg["gamma"] * disc * (torch.min(q1t, q2t) - alpha * logp2)
        q1, q2 = self.critic(self.encoder(obs), act)
        critic_loss = F.mse_loss(q1, target) + F.mse_loss(q2, target)
        self.critic_opt.zero_grad()
        critic_loss.backward()
        self.critic_opt.step()
        h = self.encoder(obs).detach()  # the actor does not shape the encoder (SAC-AE)
        a, logp = squash(*self.actor(h))
        q1p, q2p = self.critic(h, a)
        actor_loss = (alpha * logp - torch.min(q1p, q2p)).mean()
        self.actor_opt.zero_grad()
        actor_loss.backward()
        self.actor_opt.step()
        alpha_loss = -(self.log_alpha * (logp.detach() - self.dim).mean())
        self.alpha_opt.zero_grad()
        alpha_loss.backward()
        self.alpha_opt.step()
        with torch.no_grad():
            tau = self.cfg["tau"]
            for net, tgt in ((self.critic, self.target_critic),
                             (self.encoder, self.target_encoder)):
                for p, tp in zip(net.parameters(), tgt.parameters()):
                    tp.mul_(1 - tau).add_(tau * p)

    def save(self, path):
        # Everything later steps depend on, so a resumed run goes on as if it had never stopped:
        # networks and targets, temperature, optimisers, the filled part of the replay buffer
        # (as tensors: torch.save keeps their bytes out of the pickle), counters, and every
        # random generator the agent draws from (its own, numpy's global one, torch's).
        n = min(self.count, self.cfg["buffer"])
        torch.save({"format": CHECKPOINT_FORMAT, "run_key": self.run_key,
                    "encoder": self.encoder.state_dict(), "actor": self.actor.state_dict(),
                    "critic": self.critic.state_dict(),
                    "target_encoder": self.target_encoder.state_dict(),
                    "target_critic": self.target_critic.state_dict(),
                    "log_alpha": self.log_alpha.detach().clone(),
                    "actor_opt": self.actor_opt.state_dict(),
                    "critic_opt": self.critic_opt.state_dict(),
                    "alpha_opt": self.alpha_opt.state_dict(),
                    "buffer": {k: torch.from_numpy(getattr(self, k)[:n]) for k in BUFFERS},
                    "count": self.count, "steps": self.steps,
                    "rng": self.rng.bit_generator.state, "np_random": np.random.get_state(),
                    "torch_rng": torch.get_rng_state()}, path)

    def restore(self, path):
        # The file is this agent's own checkpoint (numpy and generator states, not weights only).
        state = torch.load(path, weights_only=False)
        if not isinstance(state, dict) or state.get("format") != CHECKPOINT_FORMAT:
            raise ValueError("%s is not a %s checkpoint" % (path, CHECKPOINT_FORMAT))
        if self.run_key and state["run_key"] != self.run_key:
            raise ValueError("%s was saved for run %r, this is run %r"
                             % (path, state["run_key"], self.run_key))
        n = min(state["count"], self.cfg["buffer"])
        for k in BUFFERS:
            saved = state["buffer"][k].numpy()
            if saved.shape != (n,) + getattr(self, k).shape[1:]:
                raise ValueError("%s: replay buffer %s of shape %s does not fit this agent's %s"
                                 % (path, k, saved.shape, getattr(self, k).shape))
            getattr(self, k)[:n] = saved
        for name in ("encoder", "actor", "critic", "target_encoder", "target_critic",
                     "actor_opt", "critic_opt", "alpha_opt"):
            getattr(self, name).load_state_dict(state[name])
        with torch.no_grad():
            self.log_alpha.copy_(state["log_alpha"])  # the same tensor alpha_opt updates
        self.count, self.steps = state["count"], state["steps"]
        self.rng.bit_generator.state = state["rng"]
        np.random.set_state(state["np_random"])
        torch.set_rng_state(state["torch_rng"])


def parse_args(argv):
    out = {}
    for flag, value in zip(argv[::2], argv[1::2]):
        key = flag.lstrip("-").replace("-", "_")
        if key not in DEFAULTS:
            raise SystemExit("torch_sac.py: unknown setting %s (known: %s)" % (flag, sorted(DEFAULTS)))
        out[key] = type(DEFAULTS[key])(value)
    return out


ARGS = {}

if __name__ == "__main__":
    ARGS = parse_args(sys.argv[1:])
    serve_agent(SAC)
