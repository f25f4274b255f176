# make demo  - set up .venv (if needed) and run the main job on the shipped book example
# make test  - set up .venv (if needed) and run the test suite against the installed package
#             (make test-slow: the slow tests, which CI also runs; make test-fast: the quick loop)
# make bench - benchmarks, written to benchmarks/RESULTS.md
SHELL   := /bin/bash
.SHELLFLAGS := -o pipefail -c
PY      ?= python3
VENV    := .venv
VPY     := $(VENV)/bin/python
STAMP   := $(VENV)/.ocp-installed
OUT     ?= out/book_linear
SOURCES := pyproject.toml CMakeLists.txt $(shell find ocp src -type f \( -name '*.py' -o -name '*.cpp' -o -name '*.hpp' -o -name '*.h' -o -name '*.txt' -o -name '*.js' \) 2>/dev/null)

.PHONY: demo test test-slow test-fast bench install clean

$(VPY):
	@echo "make: creating $(VENV) with $(PY)"
	@$(PY) -m venv $(VENV)
	@$(VPY) -m pip install -q --upgrade pip

# make's own CMake build folder, reused across re-installs.  A plain `pip install .` builds in
# a temporary folder instead (pyproject.toml sets none), so it never shares or spoils this one.
BUILD_DIR := build/make-{wheel_tag}
BUILD_LOG := build/make-install.log

# The build requirements are read from pyproject.toml and installed into the venv, so the
# compiled bridge is built with --no-build-isolation against the very wheels it runs with.
# The full pip/CMake log goes to $(BUILD_LOG); the console shows ninja's [k/n] progress.
$(STAMP): $(VPY) $(SOURCES)
	@echo "make: installing the build requirements into $(VENV) (pip -q)"
	@$(VPY) -m pip install -q $$($(VPY) -c "import tomllib;print(' '.join(repr(r) for r in tomllib.load(open('pyproject.toml','rb'))['build-system']['requires']))" | tr -d "'")
	@mkdir -p build
	@echo "make: building ocp-nominals: compiling the Pinocchio/CasADi bridge ocp._pinbridge (5 C++ files);"
	@echo "      the first build takes about 1-3 min on an idle 2-core machine, later ones seconds"
	@echo "      (full log: $(BUILD_LOG))"
	@start=$$(date +%s); \
	$(VPY) -m pip install -v --no-build-isolation --config-settings=build-dir="$(BUILD_DIR)" ".[test,robots]" 2>&1 \
	  | tee $(BUILD_LOG) | { grep --line-buffered -E '^ *\[[0-9]+/[0-9]+\] |^Successfully installed' || true; } \
	  || { echo "make: pip install failed; the end of $(BUILD_LOG):"; tail -n 40 $(BUILD_LOG); exit 1; }; \
	echo "make: installed in $$(( $$(date +%s) - start )) s"
	@touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/ocp compare models/book_linear.yaml --out $(OUT)

# The suite runs on every core (pytest-xdist; TEST_WORKERS=1 for one process), a test file per
# worker at a time, each worker's BLAS and OpenMP on one thread so that the workers do not
# oversubscribe the cores.
#   make test       every test but those marked slow (within 5 min on an idle 2-core machine)
#   make test-slow  only the slow ones (the book's own step, the showcase on its own grid); CI runs both
#   make test-fast  neither slow nor heavy: the edit-and-check loop (about a minute)
TEST_WORKERS ?= auto
PYTEST := cd tests && OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1 \
  ../$(VENV)/bin/python -m pytest -q -n $(TEST_WORKERS) --dist loadfile
test: $(STAMP)
	$(PYTEST) -m "not slow" $(PYTEST_ARGS)

test-slow: $(STAMP)
	$(PYTEST) -m slow $(PYTEST_ARGS)

test-fast: $(STAMP)
	$(PYTEST) -m "not slow and not heavy" $(PYTEST_ARGS)

# Only the bench extra's requirements (read from pyproject.toml like the build requirements above):
# the package itself is installed by $(STAMP), so `make bench` never re-installs or rebuilds it.
bench: $(STAMP)
	$(VPY) -m pip install -q $$($(VPY) -c "import tomllib;print(' '.join(repr(r) for r in tomllib.load(open('pyproject.toml','rb'))['project']['optional-dependencies']['bench']))" | tr -d "'")
	$(VPY) benchmarks/sensitivity.py
	$(VPY) benchmarks/run.py
	$(VPY) benchmarks/sweep.py
	OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1 $(VPY) benchmarks/real_arms.py

clean:
	rm -rf build $(VENV) out
