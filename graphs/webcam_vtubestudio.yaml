# Webcam -> face tracking -> 1-euro smoothing (scores and head pose), hold/ease on tracking loss ->
# VTube Studio's plugin API (a Live2D model's default tracking parameters).
# In VTube Studio: Settings -> "Start API (allow plugins)", port 8001. On the first run VTube Studio asks
# to allow the plugin "facegraph": click Allow once; the token is kept in your facegraph data folder.
#   facegraph run graphs/webcam_vtubestudio.yaml [--set cam.device=1] [--set vts.port=8002]
# The smoothing runs before the mapper because filter.one_euro smooths the head pose of an Expression.
# How each parameter (FaceAngleX ... CheekPuff) is computed: docs/io.md, "VTube Studio".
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
    config: {preset: arkit}          # MediaPipe's 51 ARKit names, with the pose and the gaze they carry
  - id: vts
    type: sink.vtubestudio
    inputs: {weights: rig.weights}
    config: {host: 127.0.0.1, port: 8001, plugin_name: facegraph, plugin_developer: facegraph, rate: 60}
