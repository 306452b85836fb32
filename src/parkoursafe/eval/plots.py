"""PNG plots: training curves read from TensorBoard event files, and bar charts with 95 % confidence
intervals (the navigation evaluation).

With matplotlib (the "viz" extra: pip install -e ".[viz]") they have real axes, ticks, labels and error
bars. Without it a dependency-free raster stands in: a tiny 3x5 bitmap font labels each panel with its
tag and the y range, so the PNG can be read without the CSV that is written beside it.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from parkoursafe.sensors.viz import write_png

_FONT = {  # 3x5 glyphs, rows top to bottom, 3 bits each
  "0": "111101101101111", "1": "010110010010111", "2": "111001111100111", "3": "111001111001111",
  "4": "101101111001001", "5": "111100111001111", "6": "111100111101111", "7": "111001010010010",
  "8": "111101111101111", "9": "111101111001111", "-": "000000111000000", ".": "000000000000010",
  "+": "000010111010000", " ": "000000000000000", "/": "001001010100100",
  "_": "000000000000111", ":": "000010000010000", "(": "010100100100010", ")": "010001001001010",
  "%": "101001010100101", ",": "000000000010100", "=": "000111000111000",
  "a": "010101111101101", "b": "110101110101110", "c": "011100100100011", "d": "110101101101110", "e": "111100110100111",
  "f": "111100110100100", "g": "011100101101011", "h": "101101111101101", "i": "111010010010111", "j": "001001001101010",
  "k": "101101110101101", "l": "100100100100111", "m": "101111111101101", "n": "110101101101101", "o": "010101101101010",
  "p": "110101110100100", "q": "010101101110011", "r": "110101110101101", "s": "011100010001110", "t": "111010010010010",
  "u": "101101101101111", "v": "101101101101010", "w": "101101111111101", "x": "101101010101101", "y": "101101010010010",
  "z": "111001010100111",
}


def _text(img: np.ndarray, x: int, y: int, s: str, color, scale: int = 2) -> None:
  for ch in s.lower():
    glyph = _FONT.get(ch, _FONT[" "])
    bits = np.array([int(b) for b in glyph], dtype=bool).reshape(5, 3)
    block = np.kron(bits, np.ones((scale, scale), dtype=bool))
    h, w = block.shape
    if y + h <= img.shape[0] and x + w <= img.shape[1]:
      img[y:y + h, x:x + w][block] = color
    x += 4 * scale


def _line(img, x0, y0, x1, y1, color) -> None:
  n = int(max(abs(x1 - x0), abs(y1 - y0))) + 1
  xs = np.linspace(x0, x1, n).round().astype(int)
  ys = np.linspace(y0, y1, n).round().astype(int)
  ok = (xs >= 0) & (xs < img.shape[1]) & (ys >= 0) & (ys < img.shape[0])
  img[ys[ok], xs[ok]] = color


def read_scalars(event_dir: str | Path, tags: list[str]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
  from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

  acc = EventAccumulator(str(event_dir), size_guidance={"scalars": 0})
  acc.Reload()
  have = set(acc.Tags()["scalars"])
  out = {}
  for tag in tags:
    if tag in have:
      ev = acc.Scalars(tag)
      out[tag] = (np.array([e.step for e in ev]), np.array([e.value for e in ev], dtype=np.float64))
  return out


def _pyplot():
  """matplotlib's pyplot on the Agg backend, or None without matplotlib."""
  try:
    import matplotlib
  except ImportError:
    return None
  matplotlib.use("Agg", force=True)
  import matplotlib.pyplot as plt

  return plt


def plot_curves(curves: dict[str, tuple[np.ndarray, np.ndarray]], path: str | Path, width: int = 520,
                panel_height: int = 150, backend: str = "auto") -> Path:
  """One panel per curve (x: iteration), stacked; also writes `path` with a .csv suffix. `backend`:
  "auto" (matplotlib if installed, else the raster), "matplotlib" or "raster"."""
  if not curves:
    raise ValueError("no curves to plot")
  plt = _pyplot() if backend != "raster" else None
  if plt is None and backend == "matplotlib":
    raise ImportError("matplotlib is not installed (pip install -e \".[viz]\")")
  if plt is not None:
    fig, axes = plt.subplots(len(curves), 1, figsize=(7.0, 1.9 * len(curves) + 0.4), sharex=True, squeeze=False)
    for ax, (tag, (x, y)) in zip(axes[:, 0], curves.items()):
      ax.plot(x, y, color="#1f5fbf", lw=1.2)
      ax.set_ylabel(tag.split("/")[-1], fontsize=8)
      ax.set_title(tag, fontsize=9, loc="left")
      ax.grid(alpha=0.3)
      ax.tick_params(labelsize=8)
    axes[-1, 0].set_xlabel("iteration")
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    _curves_csv(curves, path)
    return path
  img = np.full((panel_height * len(curves), width, 3), 255, dtype=np.uint8)
  for i, (tag, (x, y)) in enumerate(curves.items()):
    top = i * panel_height
    x0, x1, y0, y1 = 60, width - 10, top + 22, top + panel_height - 14
    img[y0:y1 + 1, [x0, x1]] = 180
    img[[y0, y1], x0:x1 + 1] = 180
    finite = np.isfinite(y)
    lo, hi = (float(y[finite].min()), float(y[finite].max())) if finite.any() else (0.0, 1.0)
    hi = hi if hi > lo else lo + 1.0
    _text(img, 4, top + 4, f"{tag}  iter {int(x.max()) if x.size else 0}", (0, 0, 0))
    _text(img, 2, y0, f"{hi:.3g}", (90, 90, 90))
    _text(img, 2, y1 - 10, f"{lo:.3g}", (90, 90, 90))
    if x.size > 1:
      px = x0 + (x - x.min()) / max(1, x.max() - x.min()) * (x1 - x0)
      py = y1 - (y - lo) / (hi - lo) * (y1 - y0)
      for a in range(x.size - 1):
        if finite[a] and finite[a + 1]:
          _line(img, px[a], py[a], px[a + 1], py[a + 1], (20, 90, 200))
  path = Path(path)
  write_png(path, img)
  _curves_csv(curves, path)
  return path


def _curves_csv(curves, path: Path) -> None:
  with open(path.with_suffix(".csv"), "w", newline="") as f:
    w = csv.writer(f)
    w.writerow(["tag", "iteration", "value"])
    for tag, (x, y) in curves.items():
      w.writerows((tag, int(a), float(b)) for a, b in zip(x, y))


def bar_chart_ci(panels: list[tuple[str, list[tuple[str, float, float, float]]]], path: str | Path,
                 width: int = 720, label_chars: int = 34, row: int = 18, backend: str = "auto") -> Path:
  """Horizontal bars with 95 % CI whiskers, one panel per (title, [(label, mean, low, high)]).

  Each panel has its own x axis from 0 to the largest upper bound (a rate panel whose title
  ends in "(%)" goes to 100). A row whose mean is nan is labelled "n/a" and drawn empty. `backend`:
  "auto" (matplotlib if installed, else the raster), "matplotlib" or "raster"."""
  if not panels:
    raise ValueError("no panels to plot")
  plt = _pyplot() if backend != "raster" else None
  if plt is None and backend == "matplotlib":
    raise ImportError("matplotlib is not installed (pip install -e \".[viz]\")")
  if plt is not None:
    return _bar_chart_matplotlib(plt, panels, Path(path))
  heights = [28 + row * len(bars) + 8 for _, bars in panels]
  img = np.full((sum(heights), width, 3), 255, dtype=np.uint8)
  x0, x1 = 12 + 8 * label_chars, width - 60
  top = 0
  for (title, bars), h in zip(panels, heights):
    _text(img, 4, top + 6, title, (0, 0, 0))
    finite = [v for _, m, lo, hi in bars for v in (m, lo, hi) if np.isfinite(v)]
    hi_axis = 100.0 if title.endswith("(%)") else (max(finite) * 1.1 if finite and max(finite) > 0 else 1.0)
    img[top + 24:top + h - 6, x0] = 120
    _text(img, x1 + 4, top + 6, f"{hi_axis:.3g}", (90, 90, 90))
    for i, (label, m, lo, hi) in enumerate(bars):
      y = top + 28 + i * row
      _text(img, 4, y + 2, label[:label_chars], (0, 0, 0))
      if not np.isfinite(m):
        _text(img, x0 + 6, y + 2, "n/a", (150, 150, 150))
        continue
      px = lambda v: int(round(x0 + np.clip(v / hi_axis, 0.0, 1.0) * (x1 - x0)))  # noqa: E731
      img[y + 2:y + row - 4, x0 + 1:px(m) + 1] = (70, 130, 200)
      right = px(m)
      if np.isfinite(lo) and np.isfinite(hi):
        right = px(hi)
        yc = y + (row - 2) // 2
        _line(img, px(lo), yc, px(hi), yc, (0, 0, 0))
        for v in (lo, hi):
          _line(img, px(v), yc - 4, px(v), yc + 4, (0, 0, 0))
      _text(img, min(right + 6, x1 + 4), y + 2, f"{m:.3g}", (60, 60, 60))
    top += h
  path = Path(path)
  write_png(path, img)
  return path


def _bar_chart_matplotlib(plt, panels, path: Path) -> Path:
  """The panels two per row (a suite's success rate beside its completion time), error bars = 95 % CI."""
  cols = 2 if len(panels) > 1 else 1
  rows = -(-len(panels) // cols)
  n = max(len(bars) for _, bars in panels)
  fig, axes = plt.subplots(rows, cols, figsize=(5.2 * cols, 0.45 * n + 1.2) if rows == 1 else
                           (5.2 * cols, rows * (0.45 * n + 1.1)), squeeze=False)
  for ax in axes.flat[len(panels):]:
    ax.set_visible(False)
  for ax, (title, bars) in zip(axes.flat, panels):
    labels = [b[0] for b in bars]
    m = np.array([b[1] for b in bars], dtype=float)
    lo = np.array([b[2] for b in bars], dtype=float)
    hi = np.array([b[3] for b in bars], dtype=float)
    y = np.arange(len(bars))[::-1]
    ok = np.isfinite(m)
    # a percentile-bootstrap interval need not contain the mean: matplotlib refuses negative error bars
    err = np.vstack([np.where(np.isfinite(lo), m - lo, 0.0), np.where(np.isfinite(hi), hi - m, 0.0)]).clip(min=0.0)
    ax.barh(y[ok], m[ok], xerr=err[:, ok], color="#4682c8", ecolor="black", capsize=3, height=0.6)
    finite = [v for v in np.r_[m, lo, hi] if np.isfinite(v)]
    top = 100.0 if title.endswith("(%)") else (max(finite) * 1.15 if finite and max(finite) > 0 else 1.0)
    ax.set_xlim(0, top * (1.14 if title.endswith("(%)") else 1.1))
    for yi, mi, hii, ki in zip(y, m, hi, ok):
      right = max(mi, hii) if np.isfinite(hii) else mi
      ax.text(right + top * 0.02 if ki else top * 0.02, yi, f"{mi:.3g}" if ki else "n/a", va="center", fontsize=8,
              color="#333333" if ki else "#999999")
    ax.set_yticks(y)
    ax.set_yticklabels(labels, fontsize=8)
    ax.set_title(title, fontsize=9, loc="left")
    ax.set_xlabel(title.rsplit("(", 1)[-1].rstrip(")") if "(" in title else "", fontsize=8)
    ax.grid(axis="x", alpha=0.3)
    ax.tick_params(axis="x", labelsize=8)
  fig.suptitle("mean and 95 % CI", fontsize=8, x=0.99, ha="right")
  fig.tight_layout()
  path.parent.mkdir(parents=True, exist_ok=True)
  fig.savefig(path, dpi=110)
  plt.close(fig)
  return path
