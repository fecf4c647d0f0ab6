"""sink.preview: a live web page of a running graph (frame, landmarks, weights, pose, the rig in 3D)."""
