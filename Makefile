# Two commands for a new user (see README): `make demo` and `make test`.
# Both create .venv with the project and its dependencies on first use.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
# extras installed into .venv; CI adds ray (.ci/run): `make test EXTRAS=test,ray`
EXTRAS ?= test

.PHONY: demo test bench clean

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

clean:
	rm -rf $(VENV) out
