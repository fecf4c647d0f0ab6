# Still image -> peak expression -> an animation neutral -> peak -> neutral (the paper's stage 3),
# recorded as a CSV take and keyed onto a blendShape node in Maya.
# In Maya's Script Editor (Python tab) first run:
#   import maya.cmds as cmds; cmds.commandPort(name="127.0.0.1:7001", sourceType="python")
# The blendShape node needs weight aliases named like the rig's shapes (here ARKit names; see
# `aliases` of sink.maya to map them). Keys land on frames 1..N (N = (attack+hold+release) * fps).
#   facegraph run graphs/image_to_animation.yaml --set src.path=me.jpg [--set maya.blendshape=face_bs]
#   [--set take.path=takes/other.csv] [--set anim.easing=smoothstep]
# The mapper here renames MediaPipe's ARKit scores to an ARKit-named rig; for another rig use
# mapper.mlp with that rig's trained mapper (config `model`) instead.
version: 1
mode: offline                         # every frame of the animation reaches both sinks
nodes:
  - id: src
    type: source.image
    config: {path: graphs/media/astronaut.jpg}
  - id: mesh
    type: landmarks.facemesh
    inputs: {frame: src.frame}
    config: {tracking: false, max_faces: 1}
  - id: expr
    type: regressor.blendshapes
    inputs: {landmarks: mesh.landmarks}
  - id: rig
    type: mapper.rename
    inputs: {expression: expr.expression}
    config: {preset: arkit}          # MediaPipe's 51 ARKit names unchanged (Perfect Sync)
  - id: anim
    type: animate.peak
    inputs: {in: rig.weights}
    config: {fps: 24, attack: 1.0, hold: 0.5, release: 1.0, easing: linear}   # linear as in the paper
  - id: take
    type: sink.csv
    inputs: {weights: anim.out}
    config: {path: takes/image_animation.csv, format: plain}
  - id: maya
    type: sink.maya
    inputs: {weights: anim.out}
    config: {host: 127.0.0.1, port: 7001, blendshape: blendShape1, keyframe: true, frame_offset: 1}
