"""AvoidPolicyOnDepth reuses Depth2Ray's prediction while the depth frames stand still (CPU)."""

import torch
from tensordict import TensorDict

from parkoursafe.rl.models.depth2ray import Depth2Ray, Depth2RayConfig
from parkoursafe.rl.models.policies import AvoidPolicy, AvoidPolicyOnDepth


class Tail(torch.nn.Module):  # actions = the observation's last 11 columns (the rays) and its first
  def forward(self, x):
    return torch.cat([x[:, -11:], x[:, :1]], dim=1)


class Counting(torch.nn.Module):
  def __init__(self, net):
    super().__init__()
    self.net, self.calls = net, 0

  def forward(self, x):
    self.calls += 1
    return self.net(x)


def test_unchanged_frames_reuse_the_rays_and_new_frames_recompute(tmp_path):
  torch.jit.script(Tail()).save(str(tmp_path / "tail.pt"))
  torch.manual_seed(0)
  d2r = Depth2Ray(Depth2RayConfig(depth_height=8, depth_width=8, widths=(2, 2, 2, 2))).eval()
  net = Counting(d2r)
  policy = AvoidPolicyOnDepth(AvoidPolicy(tmp_path / "tail.pt"), net, "depth", clip=100.0)
  frame = torch.rand(3, 8, 8)
  obs = lambda f: TensorDict({"avoid": torch.zeros(3, 57), "depth": f}, batch_size=[3])  # noqa: E731
  a1 = policy.act(obs(frame))
  a2 = policy.act(obs(frame.clone()))  # the same frames (another tensor): no new forward pass
  assert net.calls == 1 and torch.equal(a1, a2)
  frame[1, 3, 3] += 0.25  # in place, as the camera writes its buffer: one world's frame changed
  a3 = policy.act(obs(frame))
  assert net.calls == 2
  with torch.no_grad():
    assert torch.equal(a3[:, :11], d2r(frame))  # exactly the net's answer on the new frames
  assert not torch.equal(a3, a1)
