# Two set-up-and-go targets: `make run` and `make test` (see README).
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: run test lint results clean

$(PY):
	$(PYTHON) -m venv $(VENV)

$(STAMP): pyproject.toml | $(PY)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	touch $(STAMP)

run: $(STAMP)
	$(VENV)/bin/rollerblader-ocp simulate paper_forward

test: $(STAMP)
	$(VENV)/bin/ruff check .
	$(PY) -m pytest -q

results: $(STAMP)
	$(VENV)/bin/rollerblader-ocp simulate paper_forward
	$(VENV)/bin/rollerblader-ocp simulate paper_rotary

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache
