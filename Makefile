# pnskit — two commands do everything on a fresh machine:
#   make demo   build .venv if needed, then run the main job
#   make test   build .venv if needed, then lint and run the whole test suite
#   make lint   ruff + mypy (configured in pyproject.toml); ruff also on the notebooks' code cells
#   make docs   the documentation site (Sphinx, warnings as errors, notebooks executed) → build/docs/html
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.pnskit-installed

.PHONY: demo test lint venv bench browser clean docs

# --no-compile: bytecode is written on first import for what is imported, not for every installed file
# (40 s less on 2 cores).
$(STAMP): pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet --no-compile -e ".[dev,plan]"
	@echo "compiling the numeric kernel once, its two halves side by side (cached on disk; ~60 s on 2 cores)"
	$(PY) -c "from pnskit.kernel.warmup import warm_part; warm_part(1)" & map=$$!; \
	  $(PY) -c "from pnskit.kernel.warmup import warm_part; warm_part(0)"; step=$$?; \
	  wait $$map && test $$step = 0
	$(PY) -c "import pnskit.kernel as k; print(f'kernel ready in {k.warmup():.1f} s')"
	@touch $(STAMP)

venv: $(STAMP)

# The docs' dependencies (extra "docs"), on top of the environment.
DOCS_STAMP := $(VENV)/.pnskit-docs-installed
$(DOCS_STAMP): pyproject.toml $(STAMP)
	$(PY) -m pip install --quiet --no-compile -e ".[docs]"
	@touch $(DOCS_STAMP)

# -E: every page read anew, so the notebooks are executed on every build (once per make test).
docs: $(DOCS_STAMP)
	$(VENV)/bin/sphinx-build -E -W --keep-going -q -j auto -b html docs build/docs/html
	@echo "docs: build/docs/html/index.html"

demo: $(STAMP)
	$(VENV)/bin/pnskit demo

# Chromium for the browser test: installed through apt when missing and possible.
browser:
	@command -v chromium >/dev/null 2>&1 || { \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	    (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null) \
	      || echo "note: chromium could not be installed; the browser test will be skipped"; \
	  else echo "note: no chromium and no apt-get as root; the browser test will be skipped"; fi; }

# The notebooks are Markdown: tools/lint_notebooks.py hands their code cells to ruff as a notebook.
lint: $(STAMP)
	$(VENV)/bin/ruff check src tests benchmarks tools
	$(PY) tools/lint_notebooks.py
	$(VENV)/bin/mypy src

# The notebooks run once, in the docs build (an error in a cell fails it); the suite then checks the built site
# and lists its 15 slowest tests (the suite has a 10-minute budget on 2 cores).
# lint and docs side by side (the docs' notebooks run one at a time and leave a core to mypy).
test: $(STAMP) browser
	$(MAKE) --no-print-directory -j2 --output-sync=target lint docs
	PNSKIT_REQUIRE_DOCS=1 $(PY) -m pytest -n 2 --dist worksteal -q --durations=15 tests

# pyroboplan, a baseline of bench_mbm.py: its RRT needs numpy, Pinocchio and meshcat only, while its wheel pins drake
# and exact Pinocchio/matplotlib versions, so it goes in without its dependencies.
bench: $(STAMP)
	$(PY) -m pip install --quiet --no-deps "pyroboplan==1.3.1"
	@for f in benchmarks/bench_*.py benchmarks/map_search.py benchmarks/map_arms.py benchmarks/fig13_joint_limit.py; do echo "== $$f"; (cd benchmarks && ../$(PY) $$(basename $$f)) || exit 1; done
	$(PY) tools/bench_report.py

clean:
	rm -rf $(VENV) build src/*.egg-info .pytest_cache docs/api/generated docs/_generated
