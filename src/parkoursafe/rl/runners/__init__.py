"""The training loops: the PPO-Lagrangian runner (:mod:`.runner`), the parkour teacher's (:mod:`.parkour_runner`),
DAgger distillation of the depth student (:mod:`.distill`), and what they share: data parallelism under
``torchrun`` (:mod:`.distributed`) and the clean stop on Ctrl-C / SIGTERM (:mod:`.stop`)."""
