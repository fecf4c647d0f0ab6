# The documentation site: `mkdocs build --strict` (tests/test_docs.py runs it in CI; warnings are errors).
site_name: facegraph
docs_dir: docs
site_dir: site
strict: true
nav:
  - Home: index.md
  - Graphs and commands: graphs.md
  - Generic nodes: nodes.md
  - Node reference: nodes-reference.md
  - Face tracking: face-tracking.md
  - Stage 1: stage1.md
  - Filters: filters.md
  - I/O: io.md
  - Blender: blender.md
  - Live preview: preview.md
  - Calibrate to your face: calibration.md
  - Rigs and mappers: rigs-and-mappers.md
  - Sample rigs: rigs.md
  - Renderer: renderer.md
  - Training: training.md
  - Batch and Ray: batch.md
  - Models: models.md
  - Security: security.md
  - Python API: api.md
  - Architecture: architecture.md
  - Plugins: plugins.md
  - Testing plugins: testing.md
  - Benchmarks: benchmarks.md
validation:
  links:
    not_found: warn
    anchors: warn
