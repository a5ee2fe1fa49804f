# Everything runs from a project-local virtual environment made from python3 alone.
PYTHON ?= python3
VENV   ?= .venv
PY      = $(VENV)/bin/python
STAMP   = $(VENV)/.installed

.PHONY: demo test test-fast bench install clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -e '.[test,plots,dask,simulation-batched,mcap,crazyflie]'
	# Compile the minimiser's kernels once, into Numba's on-disk cache (about 20 s).
	$(PY) -c 'from swarmpath.optimisation.fast import warm_up; warm_up()'
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/swarmpath run corridor --out out/corridor
	$(VENV)/bin/swarmpath verify corridor out/corridor/plan.json

# The whole suite over one pytest-xdist worker per core, a module's tests on one worker (so
# a module-scoped fixture is built once; --dist loadgroup's marks are lost with pytest 9.2,
# pytest-xdist issue 1386). HYPOTHESIS_PROFILE=ci (the default): each property test's own
# number of examples (tests/conftest.py).
PYTEST = $(PY) -m pytest -q -n auto --dist loadscope

test: $(STAMP)
	$(PYTEST)

# While working: the same suite less the tests marked slow, at most 10 hypothesis examples each.
test-fast: $(STAMP)
	HYPOTHESIS_PROFILE=dev $(PYTEST) -m "not slow"

bench: $(STAMP)
	for b in benchmarks/bench_*.py; do $(PY) $$b || exit 1; done

clean:
	rm -rf $(VENV) out .pytest_cache .hypothesis
