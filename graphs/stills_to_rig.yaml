# A folder of stills (photos, or renders of the rig) -> face mesh -> the appearance stage 1 -> the
# facs50 rig's 50 weights (graphs/rigs/facs50/mapper.onnx), one JSON line per image.
# Stills run in image mode: every image is read alone (no tracking or smoothing across images).
#   facegraph run graphs/stills_to_rig.yaml --set src.path=photos/ --set out.path=-
# Scoring the mapper on renders of the rig: give the rig's neutral render as the reference, as
# training does (docs/stage1.md):
#   facegraph rig render graphs/rigs/facs50/rig.yaml -o neutral.png
#   facegraph run graphs/stills_to_rig.yaml --set src.path=renders/ --set expr.neutral_image=neutral.png
# Without a neutral image each still is read against the generic face.
version: 1
mode: offline
nodes:
  - id: src
    type: source.image
    config: {path: graphs/media/astronaut.jpg}
  - id: mesh
    type: landmarks.facemesh
    inputs: {frame: src.frame}
    config: {mirror: true}            # read as the mapper's training renders were (its report's accuracy)
  - id: expr
    type: regressor.appearance
    inputs: {frame: src.frame, landmarks: mesh.landmarks}
    config: {pose: false}
  - id: rig
    type: mapper.mlp
    inputs: {expression: expr.expression}
    config: {model: graphs/rigs/facs50/mapper.onnx}
  - id: out
    type: sink.jsonl
    inputs: {in: rig.weights}
    config: {path: out/rig_weights.jsonl, overwrite: true}   # a demo output: each run replaces it
