# Video -> face tracking -> the appearance stage 1 (landmark offsets and the face crop's HOG) -> the facs50
# rig's weights (trained mapper)
# -> smoothing -> keys on the rig's blendShape node in Maya (frame = video frame + 1), through the
# command port. In Maya's Script Editor (Python tab) first run:
#   import maya.cmds as cmds; cmds.commandPort(name="127.0.0.1:7001", sourceType="python")
# The blendShape node (here facs50_blendShape, as in graphs/rigs/facs50/rig.yaml `maya:`) needs
# weight aliases named like the rig's shapes (AU1_L, ...), or map them with maya.aliases.
#   facegraph run graphs/video_to_maya.yaml --set src.path=CLIP.mp4 [--set maya.blendshape=face_bs]
#   [--set rig.model=my_rig/mapper.onnx]      # run from the repository root
version: 1
mode: offline                         # every frame is keyed; Maya busy = wait, nothing dropped
nodes:
  - id: src
    type: source.video
    config: {path: clip.mp4}
  - id: mesh
    type: landmarks.facemesh
    inputs: {frame: src.frame}
    config: {max_faces: 1, mirror: true}   # read as the mapper's training renders were
  - id: expr
    type: regressor.appearance  # landmark offsets + the face's look, both from your neutral
    inputs: {frame: src.frame, landmarks: mesh.landmarks}
    config: {pose: false}
  - id: rig
    type: mapper.mlp
    inputs: {expression: expr.expression}
    config: {model: graphs/rigs/facs50/mapper.onnx}
  - id: smooth
    type: filter.one_euro
    inputs: {in: rig.weights}
    config: {min_cutoff: 1.0, beta: 5.0}
  - id: maya
    type: sink.maya
    inputs: {weights: smooth.out}
    config: {host: 127.0.0.1, port: 7001, blendshape: facs50_blendShape, keyframe: true, frame_offset: 1}
