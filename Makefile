# make demo: set up .venv and run the demo.  make test: set up .venv and run the tests.
# make test-ray: the Ray extra and the tests on a local two-node Ray cluster (tests/ray_cluster).
# make firmware-toolchain: Debian's ARM cross compiler and QEMU for the firmware tests.
# make mutants: the mutation score of the numeric core (mutmut), into docs/benchmarks.md.
PYTHON ?= python3.11
VENV := .venv
PY := $(VENV)/bin/python
PLUGIN_DIRS := $(sort $(dir $(wildcard plugins/*/pyproject.toml examples/*/pyproject.toml hw_bridge/pyproject.toml)))
STAMP := $(VENV)/.installed

.PHONY: demo test test-ray lint setup clean firmware-toolchain mutants

setup: $(STAMP)

$(STAMP): pyproject.toml $(addsuffix pyproject.toml,$(PLUGIN_DIRS))
	@test -x $(PY) || $(PYTHON) -m venv $(VENV) || python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q torch==2.13.0
	$(PY) -m pip install -q -e '.[dev]' $(addprefix -e ./,$(PLUGIN_DIRS))
	@touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/clae plugins
	$(VENV)/bin/clae demo velocity --out demo_out/velocity

# two workers, one per core; a test file's tests stay together (its fixtures are made once)
test: $(STAMP)
	$(PY) -m pytest -n 2 --dist loadfile

# the Ray engine on a real two-node Ray cluster on this machine (tests/ray_cluster; not in `make test`)
test-ray: $(STAMP)
	$(PY) -m pip install -q -e '.[ray]'
	CLAE_RAY_TESTS=1 $(PY) -m pytest -p no:cacheprovider tests/ray_cluster

# mutmut over the numeric core with its fast tests (about 15 min on 2 cores)
mutants: $(STAMP)
	$(PY) -m pip install -q -e '.[mutation]'
	$(PY) benchmarks/mutation_score.py

lint: $(STAMP)
	$(VENV)/bin/ruff check .

# the Cortex-M4 build and emulator of firmware/ (tests/firmware skips those checks without them)
FIRMWARE_PACKAGES := gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm

firmware-toolchain:
	@if command -v arm-none-eabi-gcc >/dev/null && command -v qemu-system-arm >/dev/null; then \
	  echo "firmware toolchain present: $$(arm-none-eabi-gcc --version | head -n1)"; \
	elif command -v apt-get >/dev/null; then \
	  apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y \
	    --no-install-recommends $(FIRMWARE_PACKAGES); \
	else \
	  echo "no apt-get: install $(FIRMWARE_PACKAGES) by hand; the target tests skip without them"; \
	fi

clean:
	rm -rf $(VENV) demo_out firmware/build
