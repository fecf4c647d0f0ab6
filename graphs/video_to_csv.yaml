# Video take: face tracking on a video file -> a Live Link Face CSV take (Epic's export layout),
# which Unreal's Live Link Face importer and the Maya/Blender Live Link CSV importers read.
#   facegraph run graphs/video_to_csv.yaml --set src.path=CLIP.mp4 --set take.path=takes/CLIP_iPhone.csv
version: 1
mode: offline                         # every frame of the file ends up in the take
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
  - id: rig                             # MediaPipe's 51 ARKit names (it has no tongueOut); sink.csv matches
    type: mapper.rename                 # them to Live Link Face's columns case-insensitively
    inputs: {expression: expr.expression}
    config: {preset: arkit}
  - id: take
    type: sink.csv
    inputs: {weights: rig.weights}
    config: {path: takes/video_iPhone.csv, format: livelinkface, fps: 60}
