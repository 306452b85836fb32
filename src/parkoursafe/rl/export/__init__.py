"""The exports a run ships and what reads them back: the parkour teacher's (:mod:`.teacher_export`), the avoid
policy's (:mod:`.avoid_export`) and the ONNX twin of each TorchScript export (:mod:`.onnx_export`)."""
