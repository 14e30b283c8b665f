# GraspLab: set-up, demo, tests and benchmarks.
# `make demo` and `make test` each run `make setup` first; setup is idempotent.

PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
DEB_PACKAGES := libusb-1.0-0 chromium

.PHONY: setup deb demo test bench lint model eval clean lock

setup: deb $(STAMP)

deb:
	@bash scripts/ensure_deb.sh $(DEB_PACKAGES)

# requirements.lock pins every dependency exactly (scripts/lock_requirements.py, `make lock`);
# pyproject.toml keeps the ranges for installs into other environments.
$(STAMP): pyproject.toml requirements.lock
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -r requirements.lock
	$(BIN)/python -m pip install --quiet --no-deps -e '.[dev]'
	@touch $(STAMP)

lock:
	$(BIN)/python scripts/lock_requirements.py

demo: setup
	$(BIN)/grasplab serve

test: setup
	$(BIN)/python -m pytest -q -n 2

bench: setup
	@for f in benchmarks/bench_*.py; do echo "== $$f"; $(BIN)/python $$f || exit 1; done

lint: setup
	$(BIN)/ruff check .

# The shipped default ranker, from scratch: 60 generated training scenes, sim labels, three
# rounds of the model's own hard examples (sim/default_model.py). Writes
# models/default_ranker.json and its card models/default_ranker.md.
model: setup
	$(BIN)/python scripts/make_default_model.py --workers 2

# The held-out eval that decides the default (arm mode, 100 rounds per kind, the heuristic
# and the model side by side): docs/eval/ and the manifest models/default.json.
eval: setup
	$(BIN)/python scripts/eval_default.py --workers 2

# The shipped CNN grasp-rectangle model (seed 002), from scratch on 2 cores: sim-labeled Cornell
# images of generated scenes, then the grid network (scripts/make_cnn_model.py). Writes
# models/cnn_grid.pt and docs/cnn/data_card.md; data and checkpoints stay in build/cnn.
cnn-model: setup
	nice -n 10 $(BIN)/python scripts/make_cnn_model.py --workers 2

clean:
	rm -rf $(VENV) build *.egg-info
