# Two entry points for a fresh machine (python3 and make are all it needs):
#   make demo   - create .venv, install, run the main job on the default model
#                 (facts, a render, a posed face, an analysis picture in out/)
#   make test   - create .venv, install with test extras, lint, run the suite
PYTHON ?= python3
VENV   ?= .venv
BIN     = $(VENV)/bin
OUT    ?= out
export VTK_DEFAULT_OPENGL_WINDOW ?= vtkEGLRenderWindow

.PHONY: demo test lint venv baselines bench clean fuzz

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(VENV)/.installed: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e ".[test]"
	touch $@

venv: $(VENV)/.installed

demo: venv
	$(BIN)/facewb info
	$(BIN)/facewb render -o $(OUT)/default-face.png --view three-quarter
	$(BIN)/facewb pose --expression joy:63 --viseme aa:aa:63 -o $(OUT)/joy.png
	$(BIN)/facewb show --plugin influence-regions --param fp=5.3 --view three-quarter -o $(OUT)/influence.png
	$(BIN)/facewb say "Bob may pay Pam." --size 320x240 -o $(OUT)/say.mp4 --report $(OUT)/say.json

lint: venv
	$(BIN)/ruff check .

test: lint
	$(BIN)/python -m pytest -q

# The reader fuzz suite with many cases (make test runs 6 per seed file).
FUZZ_CASES ?= 200
fuzz: venv
	FACEWB_FUZZ_CASES=$(FUZZ_CASES) $(BIN)/python -m pytest -q tests/fuzz

# Regenerate screenshot baselines on purpose (look at every changed image).
baselines: venv
	$(BIN)/python -m pytest -q tests/plotting --reset_image_cache

bench: venv
	for b in benchmarks/*.py; do $(BIN)/python $$b || exit 1; done

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache .ruff_cache *.egg-info
