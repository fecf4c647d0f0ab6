# Webcam -> face tracking -> 1-euro smoothing, hold/ease on tracking loss -> the iFacialMocap protocol.
# facegraph plays the iPhone app: in VSeeFace, VMagicMirror, Warudo or VNyan choose iFacialMocap as the
# tracker and enter this machine's IP as the iPhone's; the app then asks UDP port 49983 for the stream.
#   facegraph run graphs/webcam_ifacialmocap.yaml [--set cam.device=1] [--set imc.bind=0.0.0.0]
# bind 127.0.0.1 (the default) answers only this machine; 0.0.0.0 answers the network (a warning says so).
# Two programs cannot both listen on 49983 on one machine: see docs/io.md for a receiver on the same PC.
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
    config: {preset: arkit}          # MediaPipe's 51 ARKit names; sent as eyeBlink_L, mouthSmile_R, ...
  - id: imc
    type: sink.ifacialmocap
    inputs: {weights: rig.weights}
    config: {bind: 127.0.0.1, port: 49983, reply_port: 49983, rate: 60}
