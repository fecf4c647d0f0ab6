# Webcam -> face tracking -> 1-euro smoothing, hold/ease on tracking loss -> Unreal Live Link Face (UDP).
# For a MetaHuman (or any ARKit-driven face) in Unreal Engine: enable the Live Link and Live Link Face
# (Apple ARKit face support) plugins, which listen on UDP 11111 as for the iPhone app; the subject
# `facegraph` appears in Window > Live Link; pick it as the face's Live Link subject.
#   facegraph run graphs/webcam_livelink.yaml [--set cam.device=1] [--set ll.host=UNREAL_PC_IP]
# Head yaw/pitch/roll and eye angles go out in radians from the tracked pose and gaze; see docs/io.md.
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
  - id: rig
    type: mapper.rename
    inputs: {expression: hold.out}
    config: {preset: arkit}          # MediaPipe's 51 ARKit names; sink.livelink matches them case-insensitively
  - id: ll
    type: sink.livelink
    inputs: {weights: rig.weights}
    config: {host: 127.0.0.1, port: 11111, subject: facegraph, rate: 60}
