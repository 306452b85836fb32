"""The selector dataset of Eq. 19 as pure functions on arrays: episodes, refresh frames, windows, targets.

Layout (what the collector writes and these functions read):

  steps    one row per policy step, world-major and time-ordered: ``reward[s]`` is the reward the env
           returned for the action taken on observation s.
  episodes ``ep_start[e]`` (first step row), ``ep_length[e]`` (steps), ``ep_outcome[e]`` (OUTCOME_*).
  frames   one row per *distinct* sensor frame (a depth refresh or an episode's first observation, never a
           repeated copy): ``frame_ep[f]``, ``frame_t[f]`` (the step within its episode whose observation it
           is), sorted by (episode, t); the features live in arrays indexed by f.

A sample anchored at frame f (episode e, step t) is (window, target):
  window  the last n frames of e up to and including f: frames f-n+1 .. f. Windows never cross an episode
          start. With ``pad_start`` the first frames of an episode also anchor samples and their window is
          padded with the episode's first frame, exactly what the runtime selector's history holds after a
          reset (so the predictor is trained on what it will see from the first step on); without it only
          frames with n real predecessors anchor samples.
  target  r̄ = mean(reward[t .. t+m-1]) of episode e: the m rewards that follow observation t (Eq. 19's
          r_{t+1..t+m}: the reward of a step is indexed by the step after the observation it acts on).

Targets near an episode's end (fewer than m steps left):
  * the episode ended by a failure (fall, bad physics): the missing steps count as ``failure_reward``
    (default 0, the parkour reward's floor: it is clipped at 0). A fallen robot collects no more reward;
    an absorbing zero-reward state is the honest continuation, and these samples carry precisely the
    signal the selector needs (this obstacle is about to make the parkour policy fail);
  * it ended by success, a time-out, or was still running when collection stopped: the sample is dropped.
    Its future is unknown (a time-out truncates; after success the track is over), and padding it with
    anything would invent rewards.
Each sample also says whether the parkour episode fails within its horizon (``fails``: the episode failed
and at most m steps were left): the label the threshold theta is chosen against.
"""

from __future__ import annotations

import dataclasses

import numpy as np

OUTCOME_INCOMPLETE = 0  # still running when collection stopped
OUTCOME_FAILURE = 1  # failure termination (fall, too low, bad physics)
OUTCOME_SUCCESS = 2  # every waypoint reached
OUTCOME_TIMEOUT = 3  # the episode's time ran out
OUTCOME_NAMES = ("incomplete", "failure", "success", "timeout")


@dataclasses.dataclass(frozen=True)
class Episodes:
  ep_start: np.ndarray  # (E,) int64 first step row
  ep_length: np.ndarray  # (E,) int64
  ep_outcome: np.ndarray  # (E,) int8
  ep_world: np.ndarray  # (E,) int64
  step_episode: np.ndarray  # (S,) int64
  step_t: np.ndarray  # (S,) int64 step within its episode


def segment_episodes(done: np.ndarray, failed: np.ndarray, success: np.ndarray) -> Episodes:
  """Splits per-world step streams (N, T) into episodes. A world's episode ends at a step with done;
  the next step starts a new one; the last episode of a world with no done at T-1 is incomplete.
  Rows are world-major: step row s = w * T + t."""
  done, failed, success = (np.asarray(a, dtype=bool) for a in (done, failed, success))
  if done.ndim != 2 or done.shape != failed.shape or done.shape != success.shape:
    raise ValueError(f"done/failed/success must be (N, T) arrays of one shape, got {done.shape}, {failed.shape}, "
                     f"{success.shape}")
  n, t = done.shape
  start = np.zeros((n, t), dtype=bool)
  start[:, 0] = True
  start[:, 1:] = done[:, :-1]
  start = start.ravel()
  step_episode = np.cumsum(start) - 1
  ep_start = np.flatnonzero(start)
  ep_end = np.append(ep_start[1:], n * t)  # one past the last row; a world's last episode ends at its row end
  world_end = (ep_start // t + 1) * t
  ep_end = np.minimum(ep_end, world_end)
  ep_length = ep_end - ep_start
  last = ep_end - 1
  d, f, s = done.ravel()[last], failed.ravel()[last], success.ravel()[last]
  outcome = np.where(~d, OUTCOME_INCOMPLETE,
                     np.where(f, OUTCOME_FAILURE, np.where(s, OUTCOME_SUCCESS, OUTCOME_TIMEOUT)))
  step_t = np.arange(n * t) - ep_start[step_episode]
  return Episodes(ep_start=ep_start.astype(np.int64), ep_length=ep_length.astype(np.int64),
                  ep_outcome=outcome.astype(np.int8), ep_world=(ep_start // t).astype(np.int64),
                  step_episode=step_episode.astype(np.int64), step_t=step_t.astype(np.int64))


@dataclasses.dataclass(frozen=True)
class Samples:
  anchor: np.ndarray  # (M,) frame index of the newest frame of each window
  first: np.ndarray  # (M,) frame index of the first frame of the anchor's episode (the padding frame)
  target: np.ndarray  # (M,) float32 mean of the next m rewards
  fails: np.ndarray  # (M,) bool: the episode fails within the sample's horizon
  episode: np.ndarray  # (M,) episode of each sample


def window_samples(frame_ep: np.ndarray, frame_t: np.ndarray, reward: np.ndarray, ep_start: np.ndarray,
                   ep_length: np.ndarray, ep_outcome: np.ndarray, n: int, m: int, failure_reward: float = 0.0,
                   pad_start: bool = True) -> Samples:
  """Every sample of Eq. 19 (see the module docstring for the rules)."""
  if n < 1 or m < 1:
    raise ValueError(f"window length n={n} and horizon m={m} must be >= 1")
  frame_ep, frame_t = np.asarray(frame_ep, dtype=np.int64), np.asarray(frame_t, dtype=np.int64)
  if len(frame_ep) and (np.any(np.diff(frame_ep) < 0) or np.any((np.diff(frame_t) <= 0) & (np.diff(frame_ep) == 0))):
    raise ValueError("frames must be sorted by (episode, t) with one frame per step at most")
  if len(frame_ep) and np.any(frame_t >= ep_length[frame_ep]):
    raise ValueError("a frame lies beyond the end of its episode")
  idx = np.arange(len(frame_ep))
  new_ep = np.ones(len(frame_ep), dtype=bool)
  new_ep[1:] = frame_ep[1:] != frame_ep[:-1]
  first = np.maximum.accumulate(np.where(new_ep, idx, 0)) if len(idx) else idx
  enough = pad_start | (idx - first >= n - 1)
  left = ep_length[frame_ep] - frame_t  # steps t .. end of the episode
  outcome = ep_outcome[frame_ep]
  failure = outcome == OUTCOME_FAILURE
  keep = enough & ((left >= m) | failure)
  cs = np.concatenate([[0.0], np.cumsum(np.asarray(reward, dtype=np.float64))])
  row = ep_start[frame_ep] + frame_t
  take = np.minimum(left, m)
  total = cs[row + take] - cs[row] + (m - take) * float(failure_reward)
  target = (total / m).astype(np.float32)
  fails = failure & (left <= m)
  return Samples(anchor=idx[keep], first=first[keep], target=target[keep], fails=fails[keep],
                 episode=frame_ep[keep])


def low_box_clear(low_gap: np.ndarray, distance: float) -> np.ndarray:
  """(S,) float32 per-step stream of the "low_box" target: 1 where no low box lies within `distance` m ahead
  (low_gap >= distance, or inf: the nearest box ahead is tall or there is none), 0 where one does (or the base
  is beside or on it: negative gap). Its mean over the horizon is the share of the next m steps clear of one."""
  return (np.asarray(low_gap, dtype=np.float64) >= float(distance)).astype(np.float32)


def window_indices(anchor: np.ndarray, first: np.ndarray, n: int) -> np.ndarray:
  """(M, n) frame indices of each window, oldest first, the episode's first frame repeated where the
  window reaches before the episode start (works for numpy and torch integer arrays)."""
  offsets = np.arange(-(n - 1), 1)
  if hasattr(anchor, "new_tensor"):  # torch
    import torch

    offsets = torch.as_tensor(offsets, device=anchor.device)
    return torch.maximum(anchor[:, None] + offsets, first[:, None])
  return np.maximum(np.asarray(anchor)[:, None] + offsets, np.asarray(first)[:, None])


def split_episodes(num_episodes: int, val_fraction: float, seed: int) -> np.ndarray:
  """(E,) bool, True for validation episodes: a seeded draw per episode (the split is by episode, never by
  sample, so no validation window shares an episode with a training window)."""
  if not 0.0 <= val_fraction < 1.0:
    raise ValueError(f"val_fraction must be in [0, 1), got {val_fraction}")
  rng = np.random.default_rng(seed)
  return rng.random(num_episodes) < val_fraction


def feature_stats(frames: np.ndarray, eps: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
  """Per-feature mean and std (floored at eps) of (F_rows, D) frames."""
  frames = np.asarray(frames, dtype=np.float64)
  if frames.ndim != 2 or len(frames) == 0:
    raise ValueError(f"need a non-empty (rows, dim) array for normalisation stats, got shape {frames.shape}")
  return frames.mean(0).astype(np.float32), np.maximum(frames.std(0), eps).astype(np.float32)
