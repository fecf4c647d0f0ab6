# Two commands for a new user (see README): `make demo` and `make test`.
# Both create .venv with the project and its dependencies on first use.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
# extras installed into .venv; CI adds ray (.ci/run): `make test EXTRAS=test,ray`
EXTRAS ?= test

.PHONY: demo test bench blender clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[$(EXTRAS)]'
	touch $(STAMP)

# The face pipeline on the built-in sample portrait (graphs/media/astronaut.jpg): detection,
# 478 landmarks, 52 blendshapes and head pose -> out/expression.jsonl. The first run installs
# the face model into the model store (one line; see `facegraph models list`).
demo: $(STAMP)
	@mkdir -p out
	$(BIN)/facegraph run graphs/image_to_expression.yaml --stats

test: $(STAMP)
	$(BIN)/python -m pytest -q

bench: $(STAMP)
	$(BIN)/python benchmarks/engine.py

# Blender as a Python module (bpy 4.5 LTS, 373 MB) in its own venv: bpy pins numpy below 2, which the
# core's OpenCV and LiteRT cannot share. sink.blender finds it (docs/blender.md); CI makes it.
BLENDER_VENV := .venv-blender
blender: $(BLENDER_VENV)/.installed
$(BLENDER_VENV)/.installed:
	$(PYTHON) -m venv $(BLENDER_VENV)
	$(BLENDER_VENV)/bin/pip install --quiet 'bpy==4.5.18'
	touch $@

clean:
	rm -rf $(VENV) $(BLENDER_VENV) out
