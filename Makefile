# make demo  - set up .venv (if needed) and run the main job on the shipped book example
# make test  - set up .venv (if needed) and run the test suite against the installed package
# make bench - benchmarks, written to benchmarks/RESULTS.md
PY      ?= python3
VENV    := .venv
VPY     := $(VENV)/bin/python
STAMP   := $(VENV)/.ocp-installed
OUT     ?= out/book_linear
SOURCES := pyproject.toml CMakeLists.txt $(shell find ocp src -type f \( -name '*.py' -o -name '*.cpp' -o -name '*.hpp' -o -name '*.h' -o -name '*.txt' \) 2>/dev/null)

.PHONY: demo test bench install clean

$(VPY):
	$(PY) -m venv $(VENV)
	$(VPY) -m pip install -q --upgrade pip

# The build requirements are read from pyproject.toml and installed into the venv, so the
# compiled bridge is built with --no-build-isolation against the very wheels it runs with,
# and the CMake build directory (build/) is reused across re-installs.
$(STAMP): $(VPY) $(SOURCES)
	$(VPY) -m pip install -q $$($(VPY) -c "import tomllib;print(' '.join(repr(r) for r in tomllib.load(open('pyproject.toml','rb'))['build-system']['requires']))" | tr -d "'")
	$(VPY) -m pip install -q --no-build-isolation ".[test]"
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/ocp compare models/book_linear.yaml --out $(OUT)

test: $(STAMP)
	cd tests && ../$(VENV)/bin/python -m pytest -q $(PYTEST_ARGS)

# Only the bench extra's requirements (read from pyproject.toml like the build requirements above):
# the package itself is installed by $(STAMP), so `make bench` never re-installs or rebuilds it.
bench: $(STAMP)
	$(VPY) -m pip install -q $$($(VPY) -c "import tomllib;print(' '.join(repr(r) for r in tomllib.load(open('pyproject.toml','rb'))['project']['optional-dependencies']['bench']))" | tr -d "'")
	$(VPY) benchmarks/run.py

clean:
	rm -rf build $(VENV) out
