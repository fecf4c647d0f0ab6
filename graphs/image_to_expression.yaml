# Still image -> 52 blendshape scores + head pose per face, as JSON lines (one line per image).
# Runs on the built-in sample portrait unless told otherwise:
#   facegraph run graphs/image_to_expression.yaml --set src.path=me.jpg --set out.path=-
version: 1
mode: offline
nodes:
  - id: src
    type: source.image
    config: {path: graphs/media/astronaut.jpg}
  - id: mesh
    type: landmarks.facemesh          # detects on its own (faces input left unconnected)
    inputs: {frame: src.frame}
    config: {max_faces: 4}            # stills run in image mode: every image is detected and read alone
  - id: expr
    type: regressor.blendshapes
    inputs: {landmarks: mesh.landmarks}
  - id: out
    type: sink.jsonl
    inputs: {in: expr.expression}
    config: {path: out/expression.jsonl, overwrite: true}   # a demo output: each run replaces it
