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

.PHONY: demo test lint format install install-test install-rl install-bench bench experiments clean \
	test-clients install-clients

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
	$(BIN)/ruff format --check .
	$(BIN)/python -m pytest -q -n 2 tests
	$(BIN)/python -m pytest -q -n 2 --nbmake notebooks

lint: $(STAMP_TEST)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

# Formats the whole tree in place (ruff format, black style).
format: $(STAMP_TEST)
	$(BIN)/ruff format .

# mpe2 and highway-env declare pygame-ce, which clobbers pygame's files: install them without
# their dependencies (the rest of what they need is in the bench extra).
$(STAMP_BENCH): $(STAMP_TEST)
	$(BIN)/pip install --quiet -e ".[bench,dev,rl,ray,video]" "$(TORCH_PIN)"
	$(BIN)/pip install --quiet --no-deps "mpe2==1.2.0" "highway-env==1.12.2"
	$(BIN)/pip install --quiet "vmas==1.5.2" "$(TORCH_PIN)"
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

# ---------------------------------------------------------------- client libraries
# Each client library gets its own virtual environment (RLlib pins gymnasium 1.2.2, BenchMARL
# pins its TorchRL, AgileRL pulls pygame-ce), built from scratch with the versions the README's
# "Use with..." table quotes; torch is the CPU wheel, and a venv that got any CUDA package
# fails the build. `make test-clients` then runs tests/clients in each.
CLIENT_PINS_TORCHRL := benchmarl==1.5.2 torchrl==0.11.1 tensordict==0.11.0 tianshou==2.1.0
CLIENT_PINS_RLLIB := "ray[rllib]==2.61.0" gymnasium==1.2.2
# AgileRL 2.58 imports peft without declaring it.
CLIENT_PINS_AGILERL := agilerl==2.58.0 peft==0.22.0
CLIENT_TESTS_TORCHRL := tests/clients/test_torchrl.py tests/clients/test_torchrl_vector.py \
	tests/clients/test_benchmarl.py tests/clients/test_benchmarl_vector.py tests/clients/test_tianshou.py
CLIENT_TESTS_RLLIB := tests/clients/test_rllib.py
CLIENT_TESTS_AGILERL := tests/clients/test_agilerl.py
COMMA := ,
CLIENT_ENV := DSBP_CLIENT_TESTS=1 RAY_USAGE_STATS_ENABLED=0 OMP_NUM_THREADS=1

# $(1): venv folder, $(2): dsbp extras, $(3): pinned packages, $(4): modules to import,
# $(5): distributions whose versions are printed, $(6): the dsbp command the venv serves
# (its --help must run: the venv has the dsbp console script)
define client_venv
	rm -rf $(1)
	$(PY) -m venv $(1)
	$(1)/bin/python -m pip install --quiet --upgrade pip
	$(1)/bin/pip install --quiet -e ".[$(2)]" $(3) "pytest>=8" "$(TORCH_PIN)"
	@if $(1)/bin/pip list 2>/dev/null | grep -i -E '^(nvidia-|cuda-|triton )'; then \
		echo "error: $(1) got CUDA packages (above): something asked for another torch than $(TORCH_PIN)" >&2; \
		exit 1; fi
	$(1)/bin/python -c "import sys, torch; v = torch.__version__; \
		sys.exit(None if v.endswith('+cpu') else f'error: $(1) has torch {v}, not the CPU wheel')"
	$(1)/bin/python -c "import importlib; [importlib.import_module(m) for m in '$(4)'.split()]"
	$(1)/bin/dsbp $(6) --help > /dev/null
	$(1)/bin/python -c "from importlib.metadata import version as v; \
		print('$(1):', *(f'{d}=={v(d)}' for d in '$(5) torch gymnasium pettingzoo numpy'.split()))"
	touch $(1)/.stamp
endef

.venv-torchrl/.stamp: pyproject.toml
	$(call client_venv,.venv-torchrl,marl$(COMMA)tianshou,$(CLIENT_PINS_TORCHRL),benchmarl torchrl tianshou,benchmarl torchrl tensordict tianshou,marl train)
.venv-rllib/.stamp: pyproject.toml
	$(call client_venv,.venv-rllib,rllib,$(CLIENT_PINS_RLLIB),ray.rllib,ray,marl rllib)
.venv-agilerl/.stamp: pyproject.toml
	$(call client_venv,.venv-agilerl,agilerl,$(CLIENT_PINS_AGILERL),agilerl.algorithms.ippo,agilerl peft,marl)

install-clients: .venv-torchrl/.stamp .venv-rllib/.stamp .venv-agilerl/.stamp

test-clients: install-clients
	$(CLIENT_ENV) .venv-torchrl/bin/python -m pytest -q -p no:cacheprovider $(CLIENT_TESTS_TORCHRL)
	$(CLIENT_ENV) .venv-rllib/bin/python -m pytest -q -p no:cacheprovider $(CLIENT_TESTS_RLLIB)
	$(CLIENT_ENV) .venv-agilerl/bin/python -m pytest -q -p no:cacheprovider $(CLIENT_TESTS_AGILERL)

clean:
	rm -rf $(VENV) .venv-torchrl .venv-rllib .venv-agilerl build *.egg-info results
