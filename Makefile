# cosim: `make demo` runs the quarter-car scenario, `make test` runs the test suite.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: install fmus demo test test-long bench lint clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip setuptools
	$(BIN)/python -m pip install -q -e '.[test]'
	touch $(STAMP)

install: $(STAMP)

fmus: $(STAMP)
	$(BIN)/cosim build

demo: fmus
	$(BIN)/cosim run quarter-car --out results/quarter-car.csv --plot results/quarter-car.png

# the suite on TEST_JOBS pytest-xdist workers (two cores here; TEST_JOBS=0: one process), one test file per worker
# at a time (--dist loadfile: a file's module fixtures are built once)
TEST_JOBS ?= 2
test: fmus
	$(BIN)/python -m pytest -q -n $(TEST_JOBS) --dist loadfile

test-long: fmus
	$(BIN)/python -m pytest -q -n $(TEST_JOBS) --dist loadfile -m long

bench: fmus
	$(BIN)/python benchmarks/quarter_car.py
	$(BIN)/python benchmarks/units.py
	$(BIN)/python -m pip install -q -e '.[bench]'
	$(BIN)/python benchmarks/master_overhead.py
	$(BIN)/python benchmarks/memory.py
	$(BIN)/cosim bench hinge
	$(BIN)/python benchmarks/tractor_semitrailer.py
	$(BIN)/python benchmarks/ssp_native.py
	$(BIN)/python benchmarks/sweep.py
	$(BIN)/python benchmarks/isolation.py
	$(BIN)/python benchmarks/real_time.py

lint: $(STAMP)
	$(BIN)/ruff check src models tests benchmarks

clean:
	rm -rf fmus/*.fmu results .pytest_cache
