# Video take -> shape-key keyframes in a .blend: your character's file is copied and keyed, never changed.
#   facegraph run graphs/video_to_blender.yaml --set src.path=CLIP.mp4 --set keys.template=me.blend \
#       --set keys.object=Face [--set keys.head=Head] [--set keys.keys={eyeBlinkLeft: Blink_L}]
# Without a template the take goes onto a placeholder mesh in a new scene (one shape key per name).
# Needs a Blender: FACEGRAPH_BLENDER=/path/to/blender (or `make blender`); docs/blender.md.
version: 1
mode: offline                         # every frame of the file is keyed (frame 1, 2, ...)
nodes:
  - id: src
    type: source.video
    config: {path: clip.mp4}
  - id: mesh
    type: landmarks.facemesh
    inputs: {frame: src.frame}
    config: {max_faces: 1}
  - id: expr
    type: regressor.blendshapes
    inputs: {landmarks: mesh.landmarks}
  - id: rig                             # MediaPipe's 51 ARKit names: most ARKit-ready characters' shape keys
    type: mapper.rename
    inputs: {expression: expr.expression}
    config: {preset: arkit}
  - id: keys
    type: sink.blender
    inputs: {weights: rig.weights}
    config: {path: takes/video.blend, object: Face, fps: 30}
