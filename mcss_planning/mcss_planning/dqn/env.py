"""The navigation environment of the DQN baseline (spec §9.1), vectorised over parallel episodes.
Pure numpy; randomness only from the injected Generator (which scenario an episode runs on).

Dynamics: the payload centre moves ``step_m`` along the chosen grid direction (or stays); time advances by
``step_s = step_m / v_nom``; the moving obstacles follow their known motion (spec §3.4).

A step ends the episode when:

* the move meets a static obstacle or the floor (the move's ray, cast from the previous position, is
  shorter than ``step_m``): collision, −20;
* the move leaves the workspace box (same test on the box faces): out of bounds, −20;
* the payload is inside the safety margin of a moving obstacle at the middle or at the end of the move:
  collision, −20;
* the centre is within ``goal_radius_m`` of q_e: goal, +20 (the executed polyline then ends with the short
  straight move to q_e itself);
* ``max_steps`` steps have passed: time-out (a truncation: its value still bootstraps).

Every step also earns ``+10·(d_prev − d_now) − 0.01 − 0.5·max(0, 0.3 − clearance)/0.3`` where the clearance
(s_th included) is to static and moving obstacles and the floor, clamped at 0, so the proximity term
stays in [−0.5, 0] (a colliding step takes its worst value).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import List, Optional, Sequence

import numpy as np

from mcss_core.config import Scenario
from mcss_core.validation import integer

from .features import ACTION_VECTORS, N_ACTIONS, N_DIRECTIONS, STATE_DIM, STAY, DqnEnvParams, SceneBank

# why an episode ended
RUNNING, GOAL, COLLISION_STATIC, COLLISION_MOVING, OUT_OF_BOUNDS, TIMEOUT = range(6)
OUTCOME_NAMES = ("running", "goal", "collision_static", "collision_moving", "out_of_bounds", "timeout")


@dataclass
class StepResult:
    """One vector step: next states (after auto-reset where an episode ended), rewards, terminal and
    time-out flags, and for ended episodes their true final state, outcome, return and length."""

    states: np.ndarray           # (n, 46) float32, after auto-reset
    rewards: np.ndarray          # (n,)
    terminated: np.ndarray       # (n,) bool: goal, collision or out of bounds (no bootstrap)
    truncated: np.ndarray        # (n,) bool: time-out
    final_states: np.ndarray     # (n, 46): the next state before any reset (what the replay buffer keeps)
    outcomes: np.ndarray         # (n,) int: RUNNING, or why the episode ended
    episode_returns: np.ndarray  # (n,): the ended episode's return (nan while running)
    episode_lengths: np.ndarray  # (n,) int (0 while running)


class VecNavEnv:
    """``n_envs`` independent episodes, each on a scenario drawn uniformly from ``scenarios`` at reset.

    With ``fixed`` (one scenario index per env) every reset of env i uses scenario fixed[i] instead
    (greedy evaluation). ``record_paths`` keeps the centre positions of each episode; an ended episode's
    polyline is in ``finished_paths[i]``."""

    def __init__(self, scenarios: Sequence[Scenario], n_envs: int, rng: np.random.Generator,
                 params: DqnEnvParams = DqnEnvParams(), fixed: Optional[Sequence[int]] = None,
                 record_paths: bool = False):
        integer(n_envs, "n_envs", ge=1)
        self.bank = SceneBank(scenarios, params)
        if fixed is not None:
            fixed = [int(i) for i in fixed]
            if len(fixed) != n_envs or any(not 0 <= i < len(self.bank) for i in fixed):
                raise ValueError(f"fixed: expected {n_envs} indices into the {len(self.bank)} scenarios, got {fixed}")
        self.params = params
        self.n_envs = int(n_envs)
        self.rng = rng
        self.fixed = fixed
        n = self.n_envs
        self.scene = np.zeros(n, dtype=int)
        self.p = np.zeros((n, 3))
        self.v = np.zeros((n, 3))
        self.k = np.zeros(n, dtype=int)
        self.d_goal = np.zeros(n)
        self.obstacle_rays = np.zeros((n, N_DIRECTIONS))
        self.wall_rays = np.zeros((n, N_DIRECTIONS))
        self.states = np.zeros((n, STATE_DIM), dtype=np.float32)
        self.ep_return = np.zeros(n)
        self.record_paths = bool(record_paths)
        self.paths: List[List[np.ndarray]] = [[] for _ in range(n)]
        self.finished_paths: List[Optional[np.ndarray]] = [None] * n

    # -- episodes ----------------------------------------------------------------------------------
    def reset(self) -> np.ndarray:
        self._reset(np.arange(self.n_envs))
        return self.states.copy()

    def _reset(self, idx: np.ndarray) -> None:
        if idx.size == 0:
            return
        if self.fixed is not None:
            self.scene[idx] = np.asarray(self.fixed)[idx]
        else:
            self.scene[idx] = self.rng.integers(len(self.bank), size=idx.size)
        b = self.bank
        sc = self.scene[idx]
        self.p[idx] = b.start[sc]
        self.v[idx] = 0.0
        self.k[idx] = 0
        self.d_goal[idx] = np.linalg.norm(b.goal[sc] - b.start[sc], axis=1)
        self.ep_return[idx] = 0.0
        _, orays, wrays = b.cast(sc, self.p[idx])
        self.obstacle_rays[idx], self.wall_rays[idx] = orays, wrays
        mc = b.moving_clearances(sc, self.p[idx][:, None, :], np.zeros((idx.size, 1), dtype=int))[:, 0, :]
        self.states[idx] = b.states(sc, self.p[idx], self.v[idx], np.minimum(orays, wrays), self.k[idx], mc)
        if self.record_paths:
            for i in idx:
                self.paths[i] = [self.p[i].copy()]

    def step(self, actions) -> StepResult:
        a = np.asarray(actions)
        if a.shape != (self.n_envs,) or not np.issubdtype(a.dtype, np.integer):
            raise ValueError(f"actions: expected {self.n_envs} integers, got {a.dtype} {a.shape}")
        if np.any((a < 0) | (a >= N_ACTIONS)):
            raise ValueError(f"actions: every action must be in 0..{N_ACTIONS - 1}, got {a.tolist()}")
        prm, b = self.params, self.bank
        n = self.n_envs
        rows = np.arange(n)
        move = a != STAY
        p_old = self.p
        p_new = p_old + prm.step_m * ACTION_VECTORS[a]
        ai = np.where(move, a, 0)
        out_of_bounds = move & (self.wall_rays[rows, ai] < prm.step_m)
        hit_static = move & ~out_of_bounds & (self.obstacle_rays[rows, ai] < prm.step_m)
        mid_end = np.stack([0.5 * (p_old + p_new), p_new], axis=1)                     # (n, 2, 3)
        half = np.stack([2 * self.k + 1, 2 * self.k + 2], axis=1)
        mc = b.moving_clearances(self.scene, mid_end, half)                            # (n, 2, nd)
        hit_moving = ~out_of_bounds & ~hit_static & (mc.min(axis=(1, 2)) < 0.0)
        collided = out_of_bounds | hit_static | hit_moving
        d_new = np.linalg.norm(b.goal[self.scene] - p_new, axis=1)
        v_new = (p_new - p_old) / prm.step_s
        c0, orays, wrays = b.cast(self.scene, p_new)
        clearance = np.maximum(np.minimum(c0, mc[:, 1, :].min(axis=1)), 0.0)
        clearance = np.where(collided, 0.0, clearance)
        rewards = (prm.progress_weight * (self.d_goal - d_new) - prm.step_cost
                   - prm.proximity_weight * np.maximum(0.0, prm.proximity_range_m - clearance) / prm.proximity_range_m)
        goal = ~collided & (d_new <= prm.goal_radius_m)
        timeout = ~collided & ~goal & (self.k + 1 >= prm.max_steps)
        rewards = rewards + np.where(collided, prm.collision_reward, 0.0) + np.where(goal, prm.goal_reward, 0.0)
        new_states = b.states(self.scene, p_new, v_new, np.minimum(orays, wrays), self.k + 1, mc[:, 1, :])
        outcomes = np.full(n, RUNNING)
        outcomes[goal] = GOAL
        outcomes[hit_static] = COLLISION_STATIC
        outcomes[hit_moving] = COLLISION_MOVING
        outcomes[out_of_bounds] = OUT_OF_BOUNDS
        outcomes[timeout] = TIMEOUT
        self.ep_return += rewards
        self.p, self.v, self.k, self.d_goal = p_new, v_new, self.k + 1, d_new
        self.obstacle_rays, self.wall_rays = orays, wrays
        self.states = new_states
        final_states = new_states.copy()
        ended = np.nonzero(outcomes != RUNNING)[0]
        ep_ret = np.full(n, np.nan)
        ep_len = np.zeros(n, dtype=int)
        ep_ret[ended] = self.ep_return[ended]
        ep_len[ended] = self.k[ended]
        if self.record_paths:
            for i in range(n):
                self.paths[i].append(p_new[i].copy())
            for i in ended:
                self.finished_paths[i] = np.array(self.paths[i])
        self._reset(ended)
        return StepResult(self.states.copy(), rewards, goal | collided, timeout, final_states, outcomes, ep_ret, ep_len)
