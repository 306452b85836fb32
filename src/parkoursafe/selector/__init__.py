"""Policy selector (paper Sec. III-C): rollout dataset (Eq. 19), MLP/LSTM reward predictors (Eq. 17),
their training and theta, and the closed-loop switch (Eq. 18) with oracle and reach-avoid baselines.

  dataset     pure functions: episodes, windows of distinct frames, targets near episode ends
  features    the inputs (depth latent, 2-D ray fan, depth image through Depth2Ray) and the refresh mask
  collector   batched rollouts -> shards + metadata.json; loading
  predictors  MLP / LSTM, (B, n, F) -> (B,)
  train       one cell or the Table II grid; theta on validation episodes
  runtime     PolicySelector, OracleSelector, ReachAvoidSelector (NavigationMethod)
"""
