"""The deployable networks and their runtimes: the avoid policy (:mod:`.policies`), the depth student and the
parkour policy (:mod:`.student`), and Depth2Ray, depth frames to ray distances (:mod:`.depth2ray`)."""
