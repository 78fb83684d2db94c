"""Double-DQN training of the navigator (spec §9.1) on generated scenarios. Pure: torch and numpy, no ROS.

Schedule (spec §9.1 defaults, counted in environment transitions): MLP 46-256-256-27, Double DQN with a
Huber loss, Adam lr 5e-4, γ = 0.99, replay 2e5, batch 128, target network copied every 2000 steps,
ε-greedy 1.0 → 0.05 linearly over 3e5 steps, 1.5e6 steps.

DESIGN CHOICES where the spec leaves room: ``n_envs`` parallel episodes feed one replay buffer; one
gradient step per ``train_every`` transitions (default 8, i.e. one per vector step of 8 episodes);
learning starts after ``learning_starts`` transitions; gradients are clipped to norm 10; every
``eval_every`` steps the greedy policy runs once on each validation scenario (layouts of their own seeds),
and the weights kept are the best on validation (success rate, then mean return), the final ones being
reported beside them.

Reproducible: every random draw comes from ``seed`` (numpy Generators spawned from it for the episode
draws, ε-greedy and replay sampling; torch's generator for the initial weights), and torch runs with
``threads`` intra-op threads (default 1), so a rerun on the same machine repeats the training.
"""
from __future__ import annotations

import copy
import math
import sys
import time
from dataclasses import asdict, dataclass, field, fields
from typing import Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np
import torch
from torch import nn

from mcss_core.config import Scenario
from mcss_core.validation import integer, number, positive

from .env import GOAL, OUTCOME_NAMES, VecNavEnv
from .features import N_ACTIONS, STATE_DIM, DqnEnvParams
from .network import QNetwork
from .policy import rollout_greedy


@dataclass(frozen=True)
class DqnConfig:
    """Training hyper-parameters (spec §9.1 defaults; the last block is DESIGN CHOICE)."""

    total_steps: int = 1_500_000
    hidden: Tuple[int, ...] = (256, 256)
    lr: float = 5e-4
    gamma: float = 0.99
    buffer_size: int = 200_000
    batch_size: int = 128
    target_update_steps: int = 2000
    eps_start: float = 1.0
    eps_end: float = 0.05
    eps_decay_steps: int = 300_000
    # DESIGN CHOICE
    n_envs: int = 8
    train_every: int = 8
    learning_starts: int = 10_000
    grad_clip_norm: float = 10.0
    eval_every: int = 50_000
    threads: int = 1
    seed: int = 0

    def __post_init__(self):
        object.__setattr__(self, "hidden", tuple(int(h) for h in self.hidden))
        # checked, not converted: to_dict() (the saved model's metadata) keeps the values as given
        for name in ("total_steps", "buffer_size", "batch_size", "target_update_steps", "eps_decay_steps",
                     "n_envs", "train_every", "eval_every", "threads"):
            integer(getattr(self, name), name, ge=1)
        for name in ("learning_starts", "seed"):
            integer(getattr(self, name), name, ge=0)
        number(self.gamma, "gamma", gt=0.0, lt=1.0)
        positive(self.lr, "lr")
        positive(self.grad_clip_norm, "grad_clip_norm")
        if not (0.0 <= self.eps_end <= self.eps_start <= 1.0):
            raise ValueError(f"eps_start/eps_end: expected 0 <= eps_end <= eps_start <= 1, got "
                             f"{self.eps_start}, {self.eps_end}")
        if self.batch_size > self.buffer_size:
            raise ValueError(f"batch_size: {self.batch_size} exceeds buffer_size {self.buffer_size}")

    def epsilon(self, step: int) -> float:
        frac = min(1.0, step / self.eps_decay_steps)
        return self.eps_start + frac * (self.eps_end - self.eps_start)

    def to_dict(self) -> Dict:
        d = asdict(self)
        d["hidden"] = list(self.hidden)
        return d


class ReplayBuffer:
    """A ring buffer of transitions (s, a, r, s', terminal) in numpy, sampled uniformly."""

    def __init__(self, capacity: int, rng: np.random.Generator):
        self.capacity = int(capacity)
        self.rng = rng
        self.s = np.zeros((capacity, STATE_DIM), dtype=np.float32)
        self.s2 = np.zeros((capacity, STATE_DIM), dtype=np.float32)
        self.a = np.zeros(capacity, dtype=np.int64)
        self.r = np.zeros(capacity, dtype=np.float32)
        self.done = np.zeros(capacity, dtype=np.float32)
        self.size = 0
        self.pos = 0

    def add(self, s, a, r, s2, done) -> None:
        n = len(a)
        idx = (self.pos + np.arange(n)) % self.capacity
        self.s[idx], self.a[idx], self.r[idx], self.s2[idx], self.done[idx] = s, a, r, s2, done
        self.pos = int((self.pos + n) % self.capacity)
        self.size = min(self.capacity, self.size + n)

    def sample(self, batch: int):
        idx = self.rng.integers(self.size, size=batch)
        return (torch.from_numpy(self.s[idx]), torch.from_numpy(self.a[idx]), torch.from_numpy(self.r[idx]),
                torch.from_numpy(self.s2[idx]), torch.from_numpy(self.done[idx]))


@dataclass
class TrainResult:
    """The kept (best-on-validation) network, the final one, and the learning curve."""

    net: QNetwork
    final_net: QNetwork
    steps: int
    updates: int
    seconds: float
    episodes: List[Tuple[int, float, str]] = field(default_factory=list)       # (step, return, outcome)
    evaluations: List[Dict] = field(default_factory=list)                     # per eval point
    best: Optional[Dict] = None


def double_dqn_loss(online: QNetwork, target: QNetwork, batch, gamma: float) -> torch.Tensor:
    """Huber loss of Q(s, a) against r + γ·(1 − terminal)·Q_target(s', argmax_a' Q(s', a'))."""
    s, a, r, s2, done = batch
    with torch.no_grad():
        a2 = online(s2).argmax(dim=1, keepdim=True)
        q2 = target(s2).gather(1, a2).squeeze(1)
        y = r + gamma * (1.0 - done) * q2
    q = online(s).gather(1, a.unsqueeze(1)).squeeze(1)
    return nn.functional.smooth_l1_loss(q, y)


def greedy_evaluation(net: QNetwork, scenarios: Sequence[Scenario], params: DqnEnvParams) -> Dict:
    """Success rate and mean return of one greedy episode on each scenario."""
    def act(states):
        with torch.no_grad():
            return net(torch.as_tensor(states)).argmax(dim=1).numpy()

    ros = rollout_greedy(act, scenarios, params)
    ok = [r.reached_goal for r in ros]
    return {"success_rate": float(np.mean(ok)), "mean_return": float(np.mean([r.episode_return for r in ros])),
            "outcomes": [r.outcome for r in ros]}


class ProgressBar:
    """A one-line progress bar on stderr (a line every 2 % when stderr is not a terminal)."""

    def __init__(self, total: int, label: str = "train-dqn", stream=None, enabled: bool = True):
        self.total = int(total)
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = enabled
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.t0 = time.perf_counter()
        self.last_pct = -1

    def update(self, done: int, info: str = "") -> None:
        if not self.enabled:
            return
        frac = min(1.0, done / self.total)
        pct = int(frac * 50)
        if not self.tty and pct == self.last_pct and done < self.total:
            return
        self.last_pct = pct
        el = time.perf_counter() - self.t0
        rate = done / el if el > 0 else 0.0
        eta = (self.total - done) / rate if rate > 0 else float("nan")
        bar = "#" * int(frac * 30) + "." * (30 - int(frac * 30))
        eta_txt = f"{eta / 60:.0f} min" if math.isfinite(eta) else "?"
        line = (f"{self.label} [{bar}] {done}/{self.total} ({frac * 100:.0f} %) {rate:.0f} steps/s, "
                f"{el / 60:.1f} min, ETA {eta_txt} {info}")
        self.stream.write(("\r" + line + "\033[K") if self.tty else line + "\n")
        self.stream.flush()

    def close(self) -> None:
        if self.enabled and self.tty:
            self.stream.write("\n")
            self.stream.flush()


def train(scenarios: Sequence[Scenario], config: DqnConfig = DqnConfig(), params: DqnEnvParams = DqnEnvParams(),
          validation: Sequence[Scenario] = (), progress: Optional[ProgressBar] = None,
          log: Optional[Callable[[str], None]] = None, time_limit_s: Optional[float] = None) -> TrainResult:
    """Train a Double DQN on ``scenarios`` (episodes draw one uniformly at each reset).

    ``time_limit_s`` stops the training at the first vector step past that wall time (``result.steps``
    then tells how far it went). Nothing else depends on the planned total, so a run with
    ``total_steps = result.steps`` and no limit repeats the same training exactly."""
    if time_limit_s is not None and not time_limit_s > 0:
        raise ValueError(f"time_limit_s: expected a positive number, got {time_limit_s!r}")
    torch.set_num_threads(config.threads)
    torch.manual_seed(config.seed)
    root = np.random.default_rng(config.seed)
    env_rng, act_rng, buf_rng = root.spawn(3)
    env = VecNavEnv(scenarios, config.n_envs, env_rng, params)
    online = QNetwork(config.hidden)
    target = copy.deepcopy(online)
    for p in target.parameters():
        p.requires_grad_(False)
    opt = torch.optim.Adam(online.parameters(), lr=config.lr)
    buf = ReplayBuffer(config.buffer_size, buf_rng)
    t0 = time.perf_counter()
    states = env.reset()
    step = updates = 0
    owed = 0.0
    next_target = config.target_update_steps
    next_eval = config.eval_every
    episodes: List[Tuple[int, float, str]] = []
    evaluations: List[Dict] = []
    best: Optional[Dict] = None
    best_state = None
    recent: List[Tuple[float, bool]] = []
    n = config.n_envs

    def evaluate(at: int) -> None:
        nonlocal best, best_state
        if not validation:
            return
        ev = greedy_evaluation(online, validation, params)
        ev.update(step=at, epsilon=config.epsilon(at), seconds=time.perf_counter() - t0)
        evaluations.append(ev)
        key = (ev["success_rate"], ev["mean_return"])
        if best is None or key > (best["success_rate"], best["mean_return"]):
            best = {k: v for k, v in ev.items() if k != "outcomes"}
            best_state = copy.deepcopy(online.state_dict())
        if log:
            log(f"step {at}: validation success {ev['success_rate'] * 100:.0f} %, mean return "
                f"{ev['mean_return']:.2f} ({', '.join(sorted(set(ev['outcomes'])))})")

    while step < config.total_steps:
        if time_limit_s is not None and time.perf_counter() - t0 >= time_limit_s:
            if log:
                log(f"time limit of {time_limit_s / 60:.1f} min reached at step {step}")
            break
        eps = config.epsilon(step)
        explore = act_rng.random(n) < eps
        actions = act_rng.integers(N_ACTIONS, size=n)
        if not explore.all():
            with torch.no_grad():
                greedy = online(torch.from_numpy(states)).argmax(dim=1).numpy()
            actions = np.where(explore, actions, greedy)
        res = env.step(actions.astype(np.int64))
        buf.add(states, actions, res.rewards, res.final_states, res.terminated.astype(np.float32))
        states = res.states
        step += n
        for i in np.nonzero(res.outcomes)[0]:
            episodes.append((step, float(res.episode_returns[i]), OUTCOME_NAMES[res.outcomes[i]]))
            recent.append((float(res.episode_returns[i]), res.outcomes[i] == GOAL))
        recent = recent[-100:]
        if step >= config.learning_starts and buf.size >= config.batch_size:
            owed += n / config.train_every
            while owed >= 1.0:
                loss = double_dqn_loss(online, target, buf.sample(config.batch_size), config.gamma)
                opt.zero_grad(set_to_none=True)
                loss.backward()
                nn.utils.clip_grad_norm_(online.parameters(), config.grad_clip_norm)
                opt.step()
                updates += 1
                owed -= 1.0
        if step >= next_target:
            target.load_state_dict(online.state_dict())
            next_target += config.target_update_steps
        if step >= next_eval:
            evaluate(step)
            next_eval += config.eval_every
        if progress is not None:
            ret = np.mean([r for r, _ in recent]) if recent else float("nan")
            goal = np.mean([g for _, g in recent]) * 100 if recent else float("nan")
            val = f", val {evaluations[-1]['success_rate'] * 100:.0f} %" if evaluations else ""
            progress.update(min(step, config.total_steps), f"eps {eps:.2f}, return {ret:.1f}, goal {goal:.0f} %{val}")
    if not evaluations or evaluations[-1]["step"] != step:
        evaluate(step)
    if progress is not None:
        progress.close()
    final = copy.deepcopy(online).eval()
    kept = copy.deepcopy(online)
    if best_state is not None:
        kept.load_state_dict(best_state)
    return TrainResult(kept.eval(), final, step, updates, time.perf_counter() - t0, episodes, evaluations, best)


def learning_curve_png(result: TrainResult, path, title: str = "DQN training") -> None:
    """Training episode return (moving mean of 100 episodes) and goal rate, and the greedy validation
    success rate, against environment steps."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    steps = np.array([e[0] for e in result.episodes], dtype=float)
    rets = np.array([e[1] for e in result.episodes], dtype=float)
    goals = np.array([e[2] == "goal" for e in result.episodes], dtype=float)
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True)
    if len(steps):
        w = max(1, min(100, len(steps)))
        kern = np.ones(w) / w
        ax1.plot(steps, rets, ".", ms=1.5, alpha=0.25, color="tab:blue", label="episode return")
        if len(steps) >= w:
            ax1.plot(steps[w - 1:], np.convolve(rets, kern, "valid"), color="tab:blue", label=f"mean of {w}")
            ax2.plot(steps[w - 1:], 100 * np.convolve(goals, kern, "valid"), color="tab:blue",
                     label=f"training episodes reaching the goal (mean of {w}, ε-greedy)")
    if result.evaluations:
        ax2.plot([e["step"] for e in result.evaluations], [100 * e["success_rate"] for e in result.evaluations],
                 "o-", color="tab:orange", label="greedy, validation scenarios")
        ax1.plot([e["step"] for e in result.evaluations], [e["mean_return"] for e in result.evaluations],
                 "o-", color="tab:orange", label="greedy validation mean return")
    ax1.set_ylabel("return")
    ax1.legend(loc="lower right", fontsize=8)
    ax1.grid(alpha=0.3)
    ax2.set_ylabel("goal reached (%)")
    ax2.set_xlabel("environment steps")
    ax2.set_ylim(-2, 102)
    ax2.legend(loc="upper left", fontsize=8)
    ax2.grid(alpha=0.3)
    import textwrap

    fig.suptitle("\n".join(textwrap.wrap(title, 110)), fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def config_from_dict(d: Dict) -> DqnConfig:
    names = {f.name for f in fields(DqnConfig)}
    return DqnConfig(**{k: v for k, v in d.items() if k in names})
