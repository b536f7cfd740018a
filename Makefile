# Two commands on a fresh machine: `make report` and `make test`.
# Both create .venv if it is missing and install the project into it.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
OUT    ?= report
# the worked example of a user's own robot (examples/turntable): tested and reported with the rest
EXAMPLE := examples/turntable

.PHONY: report test bench bench-main clean bytecode

$(STAMP): pyproject.toml setup.py
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	touch $(STAMP)

# the project's own bytecode cache, compiled where a file changed: Python writes it on import
# too, except where PYTHONDONTWRITEBYTECODE is set (as on this machine), where every process
# (each CLI run of the tests) would otherwise compile every module again
bytecode: $(STAMP)
	$(PY) -m compileall -q crossval analytic examples

# crossval exits 1 when some case fails its tolerance: the report is still written and
# lists the failures, so make goes on; any other status (2 bad model, 3 outside the
# analytic model, 4 internal error) stops make.
report: $(STAMP) bytecode
	@$(VENV)/bin/crossval --systems $(EXAMPLE)/turntable_system.py report --out $(OUT) --animations; status=$$?; \
	if [ $$status -eq 1 ]; then echo "make report: some cases fail their tolerance; see $(OUT)/report.md"; fi; \
	test $$status -eq 0 -o $$status -eq 1

# the browser test renders index.html in headless Chromium (Debian's package; installed here
# where it is missing, so a clean machine and CI need nothing by hand); -n 2: one pytest worker
# a core (pytest-xdist): 4.5 min wall here for 8.3 min of CPU
test: $(STAMP) bytecode
	bash .ci/install-chromium
	$(PY) -m pytest tests $(EXAMPLE) --crossval-variants $(EXAMPLE)/variants -n 2

bench: $(STAMP)
	$(PY) benchmarks/run_all.py

# today's code against main at 95221f5, side by side (issue 12's targets; ~15 min)
bench-main: $(STAMP)
	$(PY) benchmarks/compare_main.py --json benchmarks/compare_main.json

clean:
	rm -rf $(OUT) .pytest_cache
