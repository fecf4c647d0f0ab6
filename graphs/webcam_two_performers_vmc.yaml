# Two performers, one webcam, two VRM avatars: the performer who starts on the left half of the frame
# drives the avatar on port 39539, the one on the right the avatar on 39540 (two VSeeFace / Warudo /
# VNyan instances, or one receiver per PC: --set left_osc.host=... --set right_osc.host=...).
#   facegraph run graphs/webcam_two_performers_vmc.yaml [--set cam.device=1]
# Each mapper's `face: left | right` is a seat: it keeps its performer when the two cross, and when one
# walks out and comes back it takes the new face near where they left (docs/rigs-and-mappers.md).
version: 1
mode: live                            # newest frame wins; late frames are dropped (counted)
nodes:
  - id: cam
    type: source.camera
    config: {device: 0, width: 640, height: 480, fps: 30}
  - id: mesh
    type: landmarks.facemesh
    inputs: {frame: cam.frame}
    config: {max_faces: 2}              # two faces tracked; the detector runs while fewer are found
  - id: expr
    type: regressor.blendshapes
    inputs: {landmarks: mesh.landmarks}
  - id: smooth
    type: filter.one_euro               # per face (track id)
    inputs: {in: expr.expression}
    config: {min_cutoff: 1.0, beta: 5.0, pose: true}
  - id: left
    type: mapper.vrm
    inputs: {expression: smooth.out}
    config: {preset: vrm0, face: left}
  - id: right
    type: mapper.vrm
    inputs: {expression: smooth.out}
    config: {preset: vrm0, face: right}
  - id: left_hold                       # a seat without its performer eases its avatar to neutral
    type: filter.hold
    inputs: {in: left.weights}
    config: {hold_ms: 500, ease_ms: 500, return_ms: 250, silence_ms: 250}
  - id: right_hold
    type: filter.hold
    inputs: {in: right.weights}
    config: {hold_ms: 500, ease_ms: 500, return_ms: 250, silence_ms: 250}
  - id: left_osc
    type: sink.osc
    inputs: {weights: left_hold.out}
    config: {host: 127.0.0.1, port: 39539, protocol: vmc}
  - id: right_osc
    type: sink.osc
    inputs: {weights: right_hold.out}
    config: {host: 127.0.0.1, port: 39540, protocol: vmc}
