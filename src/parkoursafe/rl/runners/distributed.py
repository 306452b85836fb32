"""Data-parallel helpers for the learners that are not rsl-rl runners (the DAgger student, Depth2Ray, the
selector's predictors) under ``torchrun``: one process per GPU (NCCL) or per CPU process (gloo).

Every rank steps its own worlds and computes gradients on its own data; :func:`average_gradients` makes the
gradients the mean over ranks before the optimizer step, so parameters that start equal (one
:func:`broadcast_module` from rank 0) stay equal. Without ``torchrun`` (WORLD_SIZE unset or 1) every helper is
a no-op that returns its input, so single-process runs are unchanged bit for bit.
"""

from __future__ import annotations

import os

import torch
import torch.distributed as dist


def world() -> tuple[int, int]:
  """(rank, world size): (0, 1) outside torchrun."""
  return int(os.getenv("RANK", "0")), int(os.getenv("WORLD_SIZE", "1"))


def is_distributed() -> bool:
  return world()[1] > 1


def init(device) -> bool:
  """Joins the torchrun process group (NCCL for a CUDA device, gloo otherwise) if not already joined.
  Returns whether this run is distributed."""
  if not is_distributed():
    return False
  if not dist.is_initialized():
    device = torch.device(device)
    if device.type == "cuda":
      torch.cuda.set_device(device)  # NCCL binds a process to its GPU
    dist.init_process_group(backend="nccl" if device.type == "cuda" else "gloo")
  return True


def broadcast_module(module: torch.nn.Module, src: int = 0) -> None:
  """Rank `src`'s parameters and buffers on every rank (after init and after a resume)."""
  if not is_distributed():
    return
  with torch.no_grad():
    for t in list(module.parameters()) + list(module.buffers()):
      dist.broadcast(t.data, src)


def average_gradients(params) -> None:
  """Replaces every gradient by its mean over ranks, in one all-reduce. A parameter without a gradient on
  some rank counts as a zero gradient there; one without a gradient on every rank keeps none (the optimizer
  skips it, as it would in a single process)."""
  if not is_distributed():
    return
  params = [p for p in params if p.requires_grad]
  if not params:
    return
  ref = params[0]
  has = torch.tensor([p.grad is not None for p in params], dtype=ref.dtype, device=ref.device)
  flat = torch.cat([(p.grad if p.grad is not None else torch.zeros_like(p)).reshape(-1) for p in params] + [has])
  dist.all_reduce(flat)
  flat /= world()[1]
  any_grad = flat[-len(params):] > 0
  offset = 0
  for p, keep in zip(params, any_grad.tolist()):
    n = p.numel()
    if keep:
      p.grad = flat[offset:offset + n].view_as(p).clone()
    offset += n


def average_buffers(module: torch.nn.Module) -> None:
  """Floating-point buffers (BatchNorm running statistics) averaged over ranks, so evaluation-mode outputs
  agree everywhere; integer buffers (batch counters) advance in lock step and are left alone."""
  if not is_distributed():
    return
  bufs = [b for b in module.buffers() if b.is_floating_point()]
  if not bufs:
    return
  flat = torch.cat([b.reshape(-1) for b in bufs])
  dist.all_reduce(flat)
  flat /= world()[1]
  offset = 0
  for b in bufs:
    b.copy_(flat[offset:offset + b.numel()].view_as(b))
    offset += b.numel()


def all_reduce_sum(t: torch.Tensor) -> torch.Tensor:
  """Sum over ranks, in place (the tensor must live on the process group's device)."""
  if is_distributed():
    dist.all_reduce(t)
  return t


def all_reduce_min(value: int, device) -> int:
  """The smallest of an integer over ranks (e.g. the batch count every rank can do)."""
  if not is_distributed():
    return value
  t = torch.tensor(int(value), dtype=torch.long, device=device)
  dist.all_reduce(t, op=dist.ReduceOp.MIN)
  return int(t.item())


def rank0_flag(flag: bool, device) -> bool:
  """Rank 0's decision on every rank (a time limit must stop all ranks at the same iteration)."""
  if not is_distributed():
    return flag
  t = torch.tensor(float(flag), device=device)
  dist.broadcast(t, 0)
  return bool(t.item())


def any_rank_flag(flag: bool, device) -> bool:
  """True on every rank if it is true on any (a signal may reach one rank only; all must stop together)."""
  if not is_distributed():
    return flag
  t = torch.tensor(float(flag), device=device)
  dist.all_reduce(t, op=dist.ReduceOp.MAX)
  return bool(t.item())


def barrier() -> None:
  if is_distributed() and dist.is_initialized():
    dist.barrier()


def shutdown() -> None:
  """Leaves the process group (end of a torchrun script)."""
  if dist.is_initialized():
    dist.destroy_process_group()
