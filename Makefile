# Everything runs from a project-local virtual environment made from python3 alone.
PYTHON ?= python3
VENV   ?= .venv
PY      = $(VENV)/bin/python
STAMP   = $(VENV)/.installed

.PHONY: demo test bench install clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -e '.[test,plots,dask,simulation-batched,mcap,crazyflie]'
	# Compile the minimiser's kernels once, into Numba's on-disk cache (about 20 s).
	$(PY) -c 'from swarmpath.optimisation.fast import warm_up; warm_up()'
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/swarmpath run corridor --out out/corridor --profile blend
	$(VENV)/bin/swarmpath verify corridor out/corridor/plan.json

test: $(STAMP)
	$(PY) -m pytest -q

bench: $(STAMP)
	for b in benchmarks/bench_*.py; do $(PY) $$b || exit 1; done

clean:
	rm -rf $(VENV) out .pytest_cache .hypothesis
