# Video -> one Expression packet per frame (52 blendshapes + head pose), as JSON lines.
# The fastest correct tracking graph: landmarks.facemesh detects only when it has no face to
# follow (faces input unconnected), otherwise crops from the previous frame's landmarks.
#   facegraph run graphs/track_video.yaml --set src.path=CLIP --set out.path=OUT
version: 1
mode: offline                         # block on full queues: nothing dropped, every frame out
nodes:
  - id: src
    type: source.video
    config: {path: clip.mp4}
  - id: mesh
    type: landmarks.facemesh
    inputs: {frame: src.frame}
    config: {max_faces: 1, threads: 0}
  - id: expr
    type: regressor.blendshapes
    inputs: {landmarks: mesh.landmarks}
  - id: out
    type: sink.jsonl
    inputs: {in: expr.expression}
    config: {path: out/track.jsonl, overwrite: true}   # a demo output: each run replaces it
