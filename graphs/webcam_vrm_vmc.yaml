# Webcam -> face tracking -> VRM preset expressions + head and eye bones -> VMC.
# For a VRM 0.x avatar without "Perfect Sync" shapes in VSeeFace, Warudo, VNyan (port 39539) or
# Virtual Motion Capture / VMagicMirror (--set osc.port=39540); a VRM 1.0 avatar: --set vrm.preset=vrm1.
#   facegraph run graphs/webcam_vrm_vmc.yaml [--set cam.device=1]
# The VMC bundle carries /VMC/Ext/OK and /VMC/Ext/T, the Head, LeftEye and RightEye bones and the
# VRM clips (Blink, A, Joy, ...; names are case-sensitive); see docs/io.md and docs/rigs-and-mappers.md.
version: 1
mode: live                            # newest frame wins; late frames are dropped (counted)
nodes:
  - id: cam
    type: source.camera
    config: {device: 0, width: 640, height: 480, fps: 30}
  - id: mesh
    type: landmarks.facemesh
    inputs: {frame: cam.frame}
    config: {max_faces: 1}
  - id: expr
    type: regressor.blendshapes
    inputs: {landmarks: mesh.landmarks}
  - id: smooth
    type: filter.one_euro
    inputs: {in: expr.expression}
    config: {min_cutoff: 1.0, beta: 5.0, pose: true}
  - id: hold
    type: filter.hold
    inputs: {in: smooth.out}
    config: {hold_ms: 500, ease_ms: 500, return_ms: 250, silence_ms: 250}
  - id: vrm
    type: mapper.vrm
    inputs: {expression: hold.out}
    config: {preset: vrm0}
  - id: osc
    type: sink.osc
    inputs: {weights: vrm.weights}
    config: {host: 127.0.0.1, port: 39539, protocol: vmc}
