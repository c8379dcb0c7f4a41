# Set-up and everyday commands. Everything runs inside .venv, created on first use.
PY ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP_BASE := $(VENV)/.stamp-base
STAMP_TEST := $(VENV)/.stamp-test
STAMP_RL := $(VENV)/.stamp-rl
STAMP_BENCH := $(VENV)/.stamp-bench
TORCH_PIN := torch==2.13.0
export PYGAME_HIDE_SUPPORT_PROMPT := 1
export SDL_VIDEODRIVER ?= dummy
export MPLBACKEND := Agg

.PHONY: demo test lint install install-test install-rl install-bench bench experiments clean

$(BIN)/python:
	$(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP_BASE): $(BIN)/python pyproject.toml
	$(BIN)/pip install --quiet -e ".[video]"
	touch $@

# torch is pinned to the CPU wheel that lies on this machine's disk; any other request
# pulls a multi-GB CUDA build.
$(STAMP_RL): $(STAMP_BASE)
	$(BIN)/pip install --quiet "$(TORCH_PIN)"
	$(BIN)/pip install --quiet -e ".[rl,video]" "$(TORCH_PIN)"
	touch $@

$(STAMP_TEST): $(STAMP_RL)
	$(BIN)/pip install --quiet -e ".[dev,rl,ray,video]" "$(TORCH_PIN)"
	touch $@

install: $(STAMP_BASE)
install-rl: $(STAMP_RL)
install-test: $(STAMP_TEST)

demo: $(STAMP_BASE)
	$(BIN)/dsbp demo --out results

test: $(STAMP_TEST)
	$(BIN)/ruff check .
	$(BIN)/python -m pytest -q -n 2 tests
	$(BIN)/python -m pytest -q -n 2 --nbmake notebooks

lint: $(STAMP_TEST)
	$(BIN)/ruff check .

# mpe2 and highway-env declare pygame-ce, which clobbers pygame's files: install them without
# their dependencies (the rest of what they need is in the bench extra).
$(STAMP_BENCH): $(STAMP_TEST)
	$(BIN)/pip install --quiet -e ".[bench,dev,rl,ray,video]" "$(TORCH_PIN)"
	$(BIN)/pip install --quiet --no-deps "mpe2>=1.1" "highway-env>=1.12"
	touch $@

install-bench: $(STAMP_BENCH)

bench: $(STAMP_BENCH)
	for f in benchmarks/*.py; do echo "== $$f"; $(BIN)/python $$f || exit 1; done

# The paper's studies, written under results/ (about 10 minutes on 2 cores).
experiments: $(STAMP_TEST)
	$(BIN)/dsbp integrators --out results/integrators
	$(BIN)/dsbp experiments irrt --seeds 30 --budget 5 --out results/irrt
	$(BIN)/dsbp experiments multi --seeds 20 --out results/multi
	$(BIN)/dsbp experiments scaling --seeds 10 --out results/scaling
	$(BIN)/dsbp scenarios gallery --out results/scenarios

clean:
	rm -rf $(VENV) build *.egg-info results
