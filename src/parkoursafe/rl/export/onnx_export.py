"""ONNX exports of the deployable policies, beside their TorchScript files, and a runtime for them.

* :func:`export_onnx` writes a module to ONNX (every input and output with a dynamic batch axis, so one
  file serves any number of worlds), atomically, then :func:`check_onnx` runs it in onnxruntime on
  random inputs of two batch sizes against the torch module and refuses a file that disagrees.
* :class:`OnnxModule` runs an ``.onnx`` file like a torch module (torch tensors in and out, on the
  inputs' device); :func:`load_exported` opens either format by its suffix, which is what the runtimes
  (`rl.models.policies.AvoidPolicy`, `rl.models.student.ParkourPolicy`) use.
* ``python -m parkoursafe.rl.export.onnx_export POLICY.pt --input-dim D`` converts a shipped TorchScript policy
  (one (N, D) input, one output) to ``POLICY.onnx`` beside it, checked the same way.

onnx and onnxruntime are the optional extra ``onnx`` (``pip install -e ".[onnx]"``); without them the
TorchScript files are written and loaded as before and :func:`onnx_available` is False.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import warnings
from pathlib import Path

import numpy as np
import torch

OPSET = 18
ONNX_SUFFIX = ".onnx"


def onnx_available() -> bool:
  """Whether onnx (export) and onnxruntime (check, runtime) are installed."""
  return all(importlib.util.find_spec(m) is not None for m in ("onnx", "onnxruntime"))


def _require() -> None:
  if not onnx_available():
    raise ModuleNotFoundError("ONNX needs onnx and onnxruntime: pip install -e \".[onnx]\"")


class OnnxModule:
  """An ONNX file run by onnxruntime on the CPU, called like the torch module it was exported from:
  torch tensors in (positionally, in the file's input order), a tensor or a tuple of tensors out, on
  the device of the first input."""

  def __init__(self, path: str | os.PathLike):
    _require()
    import onnxruntime as ort

    self.path = Path(path)
    opts = ort.SessionOptions()
    opts.log_severity_level = 3
    try:
      self.session = ort.InferenceSession(str(self.path), opts, providers=["CPUExecutionProvider"])
    except Exception as e:  # noqa: BLE001 -- onnxruntime raises its own exception types
      raise RuntimeError(f"could not load {self.path} as ONNX: {type(e).__name__}: {e}") from e
    self.input_names = [i.name for i in self.session.get_inputs()]
    self.output_names = [o.name for o in self.session.get_outputs()]

  def __call__(self, *inputs: torch.Tensor):
    if len(inputs) != len(self.input_names):
      raise ValueError(f"{self.path} takes {len(self.input_names)} inputs ({self.input_names}), got {len(inputs)}")
    device = inputs[0].device if inputs else torch.device("cpu")
    feed = {n: x.detach().to("cpu", torch.float32).numpy() for n, x in zip(self.input_names, inputs)}
    out = [torch.from_numpy(np.ascontiguousarray(y)).to(device) for y in self.session.run(None, feed)]
    return out[0] if len(out) == 1 else tuple(out)

  def eval(self) -> OnnxModule:
    return self

  def named_buffers(self):  # no recurrent state buffers: every state is an explicit input
    return iter(())


def load_exported(path: str | os.PathLike, device: str | torch.device = "cpu"):
  """An exported policy file: ``.onnx`` through :class:`OnnxModule`, anything else as TorchScript."""
  path = Path(path)
  if path.suffix == ONNX_SUFFIX:
    return OnnxModule(path)
  return torch.jit.load(str(path), map_location=device)


def _outputs(y) -> list[torch.Tensor]:
  return list(y) if isinstance(y, (tuple, list)) else [y]


@torch.no_grad()
def check_onnx(path: str | os.PathLike, module, inputs: tuple[torch.Tensor, ...], batch_sizes=(1, 5), seed: int = 0,
               atol: float = 1e-4, rtol: float = 1e-4) -> float:
  """Runs the ONNX file and `module` on random inputs shaped like `inputs` (their batch size replaced by
  each of `batch_sizes`); ValueError naming the file if any output differs. Returns the largest
  absolute difference."""
  ort_module = OnnxModule(path)
  gen = torch.Generator().manual_seed(seed)
  worst = 0.0
  for n in batch_sizes:
    xs = tuple(torch.randn((n, *x.shape[1:]), generator=gen, dtype=torch.float32) for x in inputs)
    want, got = _outputs(module(*xs)), _outputs(ort_module(*xs))
    if len(want) != len(got):
      raise ValueError(f"{path}: {len(got)} outputs, the torch module gives {len(want)}")
    for k, (w, g) in enumerate(zip(want, got)):
      if tuple(w.shape) != tuple(g.shape):
        raise ValueError(f"{path}: output {k} has shape {tuple(g.shape)}, torch gives {tuple(w.shape)} (batch {n})")
      w = w.float().cpu()
      if not torch.allclose(g, w, atol=atol, rtol=rtol):
        raise ValueError(f"{path}: output {k} differs from torch by {float((g - w).abs().max()):.3g} (batch {n})")
      worst = max(worst, float((g - w).abs().max()) if w.numel() else 0.0)
  return worst


@torch.no_grad()
def export_onnx(module, inputs: tuple[torch.Tensor, ...], path: str | os.PathLike, input_names: list[str],
                output_names: list[str], check: bool = True) -> Path:
  """Writes `module` (an nn.Module or a TorchScript module, on the CPU) to the ONNX file `path`
  atomically, with a dynamic batch axis on every input and output; checked against torch first."""
  _require()
  path = Path(path)
  path.parent.mkdir(parents=True, exist_ok=True)
  tmp = path.with_name(path.name + ".tmp")
  axes = {name: {0: "batch"} for name in [*input_names, *output_names]}
  with warnings.catch_warnings():
    warnings.simplefilter("ignore")  # the TorchScript-based exporter's deprecation notice
    torch.onnx.export(module, tuple(inputs), str(tmp), export_params=True, opset_version=OPSET, dynamo=False,
                      input_names=list(input_names), output_names=list(output_names), dynamic_axes=axes)
  try:
    if check:
      check_onnx(tmp, module, inputs)
  except Exception:
    tmp.unlink(missing_ok=True)
    raise
  os.replace(tmp, path)
  return path


def convert_torchscript(path: str | os.PathLike, input_dim: int, out: str | os.PathLike | None = None) -> Path:
  """A TorchScript policy file with one (N, input_dim) input and one output -> ONNX (input "obs", output
  "actions"), beside it unless `out` is given, checked against the TorchScript module."""
  path = Path(path)
  module = torch.jit.load(str(path), map_location="cpu").eval()
  out = Path(out) if out is not None else path.with_suffix(ONNX_SUFFIX)
  return export_onnx(module, (torch.zeros(1, int(input_dim)),), out, ["obs"], ["actions"])


def main(argv=None) -> int:
  ap = argparse.ArgumentParser(description="Convert a TorchScript policy export to ONNX (checked against torch).")
  ap.add_argument("policy", help="TorchScript file with one (N, D) input, e.g. assets/policies/avoid/policy.pt")
  ap.add_argument("--input-dim", type=int, required=True, help="D, the observation size (the avoid policy: 57)")
  ap.add_argument("--out", default=None, help="the .onnx file (default: beside the policy)")
  args = ap.parse_args(argv)
  print(convert_torchscript(args.policy, args.input_dim, args.out))
  return 0


if __name__ == "__main__":
  raise SystemExit(main())
