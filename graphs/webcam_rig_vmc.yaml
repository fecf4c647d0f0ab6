# Webcam -> face tracking -> the appearance stage 1 (landmark offsets and the face crop's HOG) -> the
# facs50 rig's 50 FACS weights
# (the trained stage-2 mapper, graphs/rigs/facs50/mapper.onnx) -> 1-euro smoothing, hold/ease on
# tracking loss -> OSC VMC (/VMC/Ext/Blend/Val with the rig's names: AU1_L ... gazeDown).
#   facegraph run graphs/webcam_rig_vmc.yaml [--set cam.device=1] [--set osc.port=39540]
# Your own rig: train its mapper (docs/training.md) and
#   --set rig.model=path/to/mapper.onnx
# The stage 1 reads offsets from your neutral face: estimated from your resting face after the first
# second, or captured: --set expr.calibration=me --set expr.osc_port=9001, then send OSC
# /facegraph/neutral to 127.0.0.1:9001 while holding still (docs/stage1.md). The filters run on the
# rig's weights after the mapper. Run from the repository root (the model path is relative).
version: 1
mode: live                            # newest frame wins; late frames are dropped (counted)
nodes:
  - id: cam
    type: source.camera
    config: {device: 0, width: 640, height: 480, fps: 30}
  - id: mesh
    type: landmarks.facemesh
    inputs: {frame: cam.frame}
    config: {max_faces: 1, mirror: true}   # read as the mapper's training renders were
  - id: expr
    type: regressor.appearance  # landmark offsets + the face's look, both from your neutral
    inputs: {frame: cam.frame, landmarks: mesh.landmarks}
    config: {pose: false}
  - id: rig
    type: mapper.mlp
    inputs: {expression: expr.expression}
    config: {model: graphs/rigs/facs50/mapper.onnx}
  - id: smooth
    type: filter.one_euro
    inputs: {in: rig.weights}
    config: {min_cutoff: 1.0, beta: 5.0}
  - id: hold
    type: filter.hold
    inputs: {in: smooth.out}
    config: {hold_ms: 500, ease_ms: 500, return_ms: 250, silence_ms: 250}
  - id: osc
    type: sink.osc
    inputs: {weights: hold.out}
    config: {host: 127.0.0.1, port: 39539, protocol: vmc}
