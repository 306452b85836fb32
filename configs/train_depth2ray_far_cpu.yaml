# train_depth2ray_far.yaml on a laptop CPU: 128 worlds and 60 k samples, as train_depth2ray_cpu.yaml.
base: train_depth2ray_far.yaml
env:
  num_envs: 128
data:
  num_samples: 60000
train:
  epochs: 12
