"""Saved calibrations and the triggers that take them: a library the face regressors, the mappers
and the preview share (store.py: the calibration files; trigger.py: the OSC trigger). No node types."""
