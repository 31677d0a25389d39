# Two commands do all the set-up: `make run` and `make test`.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
BASE   := $(VENV)/.installed
TEST   := $(VENV)/.installed-test

.PHONY: install run test bench clean

install: $(BASE)

$(BASE): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e .
	$(PY) -m tiltcore.warm
	touch $@

$(TEST): $(BASE)
	$(PY) -m pip install -q -e '.[test]'
	touch $@

run: $(BASE)
	$(VENV)/bin/tilt serve

# kernels are compiled before the tests (a few seconds when they are): after
# a pull that changed the engine, the live-service tests would wait for it
test: $(TEST)
	$(PY) -m tiltcore.warm
	$(PY) -m pytest -q

bench: $(BASE)
	$(PY) bench/engine.py

clean:
	rm -rf $(VENV) build *.egg-info
