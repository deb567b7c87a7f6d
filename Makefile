# Two commands for a newcomer:  make leaderboard  and  make test
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: test typecheck leaderboard install bench lint clean

$(STAMP): pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -c constraints.txt torch==2.13.0
	$(BIN)/pip install -q -c constraints.txt -e '.[dev]'
	touch $(STAMP)

install: $(STAMP)

# the full suite (slow tests included), then the 15 slowest; `-m "not slow"` for a quick pass
test: typecheck
	MPLBACKEND=Agg $(BIN)/python -m pytest -q --durations=15

# mypy on model, envs and agents as the installed package octarm_gym (tools/typecheck.py)
typecheck: $(STAMP)
	$(BIN)/python tools/typecheck.py

leaderboard: $(STAMP)
	MPLBACKEND=Agg $(BIN)/octarm leaderboard --quick

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_dynamics.py

lint: $(STAMP)
	$(BIN)/ruff check .

clean:
	rm -rf $(VENV) build *.egg-info
