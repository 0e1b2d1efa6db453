# bssrdf-ref: every target sets up the local virtual environment (.venv) when it is missing.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-stamp
DOCS_STAMP := $(VENV)/.docs-stamp
KERNELS := $(VENV)/.kernels-stamp

.PHONY: test test-all reports references docs bench clean

# constraints.txt: the dependency versions the stored references and docs were made with; pip
# byte-compiles on one core (about half of its install time), compileall -j 0 on every core (the
# dependencies and this project's packages: where PYTHONDONTWRITEBYTECODE is set, a package never
# byte-compiled is compiled again from source by every command, ~80 ms a start). A failed
# byte-compile only costs speed.
$(STAMP): pyproject.toml constraints.txt
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check --no-compile -c constraints.txt -e '.[test,dask]'
	-$(PY) -m compileall -q -j 0 $$($(PY) -c 'import sysconfig; print(sysconfig.get_path("purelib"))') \
		bssrdf_ref montecarlo profiles reports > /dev/null
	touch $(STAMP)

# the tracer's kernels compiled into numba's cache (its time: the docstring of
# montecarlo/compiled.py), so that the first trace starts at once; a failed compile fails the
# target. The targets that trace depend on it; the report, which reads the stored runs and traces
# nothing, does not (numba recompiles a kernel whose sources changed on its own, when it is used).
$(KERNELS): $(STAMP)
	$(PY) -m montecarlo.compiled
	touch $(KERNELS)

## make test: the default test run (a few minutes on 2 cores; long runs are marked slow)
test: $(KERNELS)
	$(PY) -m pytest

## make test-all: every test, the slow statistical ones included (and the API reference's build)
test-all: $(KERNELS) $(DOCS_STAMP)
	$(PY) -m pytest -m "slow or not slow"

## make reports: the comparison plots and tables into reports/out/ from the stored references (no
## tracer kernels: the report traces nothing)
reports: $(STAMP)
	$(VENV)/bin/bssrdf-ref report

## make references: regenerate every stored reference curve (resumable; both cores, or a dask
## cluster with SCHEDULER=local or SCHEDULER=tcp://host:8786)
references: $(KERNELS)
	$(PY) -m profiles $(if $(SCHEDULER),--scheduler $(SCHEDULER))
	$(PY) -m profiles.disk_images

## make docs: the API reference, built from the docstrings, into docs/_build/html (Sphinx, numpydoc)
$(DOCS_STAMP): $(STAMP)
	$(PY) -m pip install --quiet --disable-pip-version-check -c constraints.txt -e '.[test,dask,docs]'
	touch $(DOCS_STAMP)

docs: $(DOCS_STAMP)
	$(PY) -m sphinx -W --keep-going -q -b html docs/api docs/_build/html
	@echo "the API reference: docs/_build/html/index.html"

## make bench: model, tracer and render-estimator throughput
bench: $(KERNELS)
	$(PY) benchmarks/bench_models.py
	$(PY) benchmarks/bench_tracer.py
	$(PY) benchmarks/bench_render.py
	$(PY) benchmarks/bench_startup.py

clean:
	rm -rf $(VENV) .pytest_cache .hypothesis build *.egg-info docs/_build docs/api/generated
	find . -name __pycache__ -type d -prune -exec rm -rf {} +
