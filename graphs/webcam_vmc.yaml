# Webcam -> face tracking -> neutral calibration, 1-euro smoothing, hold/ease on tracking loss -> VMC.
# For VSeeFace, Warudo, VNyan (OSC/VMC receiver on port 39539, a "Perfect Sync" ARKit-named model).
#   facegraph run graphs/webcam_vmc.yaml [--set cam.device=1] [--set osc.port=39540]
# Calibration: the first run asks for a neutral face for 30 frames (1 s) and saves it as
# calibration `default`; later runs load it. Recalibrate with --set cal.capture=true, or at any
# time by sending an OSC message to /facegraph/calibrate on 127.0.0.1:39570. Use another
# --set cal.name=NAME per performer. The filters work on the tracker's own coefficient names,
# before the rig mapper, so one calibration serves every rig. See README "Filters".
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
  - id: cal
    type: filter.calibrate
    inputs: {in: expr.expression}
    config: {name: default, capture: auto, frames: 30, osc_port: 39570}
  - id: smooth
    type: filter.one_euro
    inputs: {in: cal.out}
    config: {min_cutoff: 1.0, beta: 5.0, pose: true}
  - id: hold
    type: filter.hold
    inputs: {in: smooth.out}
    config: {hold_ms: 500, ease_ms: 500, return_ms: 250, silence_ms: 250}
  - id: rig
    type: mapper.rename
    inputs: {expression: hold.out}
    config: {preset: arkit}          # MediaPipe's 51 ARKit names unchanged (Perfect Sync)
  - id: osc
    type: sink.osc
    inputs: {weights: rig.weights}
    config: {host: 127.0.0.1, port: 39539, protocol: vmc}
