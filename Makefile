# Two commands do all the set-up: `make run` and `make test`.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
BASE   := $(VENV)/.installed
TEST   := $(VENV)/.installed-test
# the versions CI tested; `make lock` refreshes them
LOCK   := constraints.txt

.PHONY: install run test bench lock clean

install: $(BASE)

$(BASE): pyproject.toml $(LOCK)
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q -c $(LOCK) --upgrade pip
	$(PY) -m pip install -q -c $(LOCK) -e .
	touch $@

$(TEST): $(BASE)
	$(PY) -m pip install -q -c $(LOCK) -e '.[test]'
	touch $@

# the service answers at once; on the first run its workers compile the
# kernels in the background (the log and /api/health say how far they are)
run: $(BASE)
	$(VENV)/bin/tilt serve

# kernels are compiled before the tests (a few seconds when they are): after
# a pull that changed the engine, the live-service tests would wait for it;
# the tests then run on every core, each core taking the next test as it frees
# (work stealing: the modes that group tests by module keep one of the contract
# test's operations, which share a node id); bytecode is written even where
# PYTHONDONTWRITEBYTECODE is set, since the suite starts a hundred Pythons and
# pytest rewrites the asserts of hypothesis and schemathesis in each of them
test: $(TEST)
	PYTHONDONTWRITEBYTECODE= $(PY) -m tiltcore.warm
	PYTHONDONTWRITEBYTECODE= $(PY) -m pytest -q -n auto --dist worksteal

bench: $(BASE)
	$(PY) bench/engine.py

# the newest releases pyproject.toml admits, installed in a scratch venv and
# written to $(LOCK); then `make test` installs and checks them
lock:
	rm -rf .venv-lock
	$(PYTHON) -m venv .venv-lock
	.venv-lock/bin/python -m pip install -q --upgrade pip
	.venv-lock/bin/python -m pip install -q -e '.[test]'
	{ echo "# Versions the suite passed with: make run and make test install these (make lock refreshes them)."; \
	  .venv-lock/bin/python -m pip freeze --all --exclude-editable | grep -v '^setuptools=='; } > $(LOCK)
	rm -rf .venv-lock

clean:
	rm -rf $(VENV) build *.egg-info
