# Generic demo: three sine channels through a pass-through stage into a JSON-lines file.
version: 1
mode: offline
nodes:
  - id: sine
    type: source.sine
    config: {names: [jawOpen, eyeBlinkLeft, eyeBlinkRight], fps: 0, count: 90, noise: 0.02}
  - id: stage
    type: util.delay
    inputs: {in: sine.weights}
  - id: out
    type: sink.jsonl
    inputs: {in: stage.out}
    config: {path: out/demo.jsonl, overwrite: true}   # a demo output: each run replaces it
