# PathFormer: two commands do all the set-up on a fresh Debian bookworm machine:
#   make demo   the main job on the embedded default model
#   make test   every test (Python, C++, sanitizers, a brief run of every fuzz target)
# Each installs what it needs on first use and is a quick no-op the second time.
SHELL := /bin/bash
ROOT := $(abspath .)
PYTHON ?= python3
VENV := $(ROOT)/.venv
VPY := $(VENV)/bin/python
BUILD := $(ROOT)/build
ORT_PREFIX := $(ROOT)/third_party/onnxruntime
STAMPS := $(ROOT)/.stamps
JOBS ?= $(shell nproc)
export PATHFORMER_CACHE ?= $(ROOT)/.cache/pathformer

.PHONY: all setup apt venv ort build test test-python test-cpp test-sanitize demo clean corpus-full security-table real-cell view-test fuzz-build fuzz fuzz-smoke trials soak view-bench

all: build

$(STAMPS):
	@mkdir -p $(STAMPS)

# Debian packages (re-checked when the list changes).
$(STAMPS)/apt: .ci/debian-packages.txt .ci/setup_apt.sh | $(STAMPS)
	bash .ci/setup_apt.sh
	@touch $@
apt: $(STAMPS)/apt

# Python venv with the training package installed editable.
$(STAMPS)/venv: python_train/pyproject.toml $(STAMPS)/apt | $(STAMPS)
	@test -x $(VPY) || $(PYTHON) -m venv $(VENV)
	$(VPY) -m pip install -q --upgrade pip
	$(VPY) -m pip install -q -e 'python_train[test]'
	@touch $@
venv: $(STAMPS)/venv

# ONNX Runtime headers + shared library for the C++ side (see third_party_notes.md).
$(STAMPS)/ort: .ci/setup_onnxruntime.sh $(STAMPS)/venv | $(STAMPS)
	bash .ci/setup_onnxruntime.sh $(ORT_PREFIX) $(VPY)
	@touch $@
ort: $(STAMPS)/ort

$(BUILD)/CMakeCache.txt: $(STAMPS)/ort $(STAMPS)/venv
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release -DPATHFORMER_PYTHON=$(VPY)

build: $(BUILD)/CMakeCache.txt
	cmake --build $(BUILD) -j$(JOBS)

setup: build

test-python: $(STAMPS)/venv
	cd python_train && $(VPY) -m pytest -q ../tests/python

test-cpp: build
	cd $(BUILD) && ctest --output-on-failure -j$(JOBS) -LE 'real_cell_long|browser'

# The real cell's long suites: the faults with their reaction times, 20 reaches and 10
# pick-and-place tasks through pathformer-xarm, the real xarm-python-sdk and the controller
# stand-in (tests/integration/driver_real.py).
real-cell: build
	cd $(BUILD) && ctest --output-on-failure -L real_cell_long

# The operator view in headless Chromium (playwright) against the twin and the daemon.
view-test: build
	cd $(BUILD) && ctest --output-on-failure -L browser

# The operator view's CPU and memory while streaming, and the daemon's plan latency with and
# without it (same requests, dry run; prints JSON, writes build/tests/integration/view_cost.json).
view-bench: build
	tests/integration/netns_run.sh $(VPY) tests/integration/view_cost.py --bin-dir $(BUILD)/cpp/apps/rt \
	  --lcm-py $(BUILD)/generated/python --out $(BUILD)/tests/integration

# The C++ unit tests again under AddressSanitizer + UBSan (integration suites excluded: they
# run the same binaries' code over LCM and take minutes).
ASAN_BUILD := $(ROOT)/build-asan
$(ASAN_BUILD)/CMakeCache.txt: $(STAMPS)/ort $(STAMPS)/venv
	cmake -S . -B $(ASAN_BUILD) -DCMAKE_BUILD_TYPE=RelWithDebInfo -DPATHFORMER_SANITIZE=address,undefined -DPATHFORMER_PYTHON=$(VPY)

test-sanitize: $(ASAN_BUILD)/CMakeCache.txt
	cmake --build $(ASAN_BUILD) -j$(JOBS)
	cd $(ASAN_BUILD) && ASAN_OPTIONS=detect_leaks=0:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
	  ctest --output-on-failure -j$(JOBS) -LE integration -E 'bench_smoke|PythonParity'

# libFuzzer targets (tests/fuzz, docs/fuzzing.md) under ASan + UBSan, built with clang-14 in their own
# directory. `make fuzz` runs each for FUZZ_RUNS inputs; `make fuzz-smoke` (part of `make test`) replays
# the committed regression inputs and runs each target for a few seconds (the clang build of only the
# units under test takes about 2 CPU-minutes).
FUZZ_BUILD := $(ROOT)/build-fuzz
FUZZ_RUNS ?= 1000000
FUZZ_SMOKE_RUNS ?= 20000
$(FUZZ_BUILD)/CMakeCache.txt: $(STAMPS)/ort $(STAMPS)/venv
	cmake -S . -B $(FUZZ_BUILD) -DPATHFORMER_FUZZ=ON -DPATHFORMER_BUILD_TESTS=OFF -DCMAKE_BUILD_TYPE=RelWithDebInfo \
	  -DCMAKE_C_COMPILER=clang-14 -DCMAKE_CXX_COMPILER=clang++-14 -DPATHFORMER_PYTHON=$(VPY)

fuzz-build: $(FUZZ_BUILD)/CMakeCache.txt
	cmake --build $(FUZZ_BUILD) -j$(JOBS) --target fuzz_all

fuzz: fuzz-build
	bash tests/fuzz/run_fuzzers.sh $(FUZZ_BUILD) $(FUZZ_RUNS)

fuzz-smoke: fuzz-build
	FUZZ_MAX_TIME=5 bash tests/fuzz/run_fuzzers.sh $(FUZZ_BUILD) $(FUZZ_SMOKE_RUNS)

test: test-python test-cpp test-sanitize fuzz-smoke

demo: build
	$(VPY) -m pathformer.demo

# The security table of docs/security.md: 10,000 attack messages of each kind against the daemon
# and the twin while tasks run (a few minutes; the integration label runs 300 of each).
security-table: build
	bash tests/integration/netns_run.sh $(VPY) tests/integration/driver.py --suite security --attempts 10000 \
	  --bin-dir $(BUILD)/cpp/apps/rt --lcm-py $(BUILD)/generated/python --out $(ROOT)/out/security-table

# The paper's D2 and D3 trials at full size (docs/trials.md): 100 per task and range, 120
# instructions, each with the daemon's own perception and with the oracle. Hours; resumable (run
# it again to continue). TRIALS_OUT, TRIALS_SEED, TRIALS_D2 and TRIALS_D3 override the defaults.
TRIALS_OUT ?= $(ROOT)/out/trials
TRIALS_SEED ?= 0
TRIALS_D2 ?= 100
TRIALS_D3 ?= 120
trials: build
	for src in "" --oracle; do \
	  $(VPY) -m pathformer.cli trials --suite d2 --trials $(TRIALS_D2) --seed $(TRIALS_SEED) --out $(TRIALS_OUT)/d2 $$src || exit 1; \
	  $(VPY) -m pathformer.cli trials --suite d3 --trials $(TRIALS_D3) --seed $(TRIALS_SEED) --out $(TRIALS_OUT)/d3 $$src || exit 1; \
	done

# The soak (tests/integration/soak.py, docs/soak.md): the twin and the daemon over real LCM for
# DURATION seconds of mixed traffic (reaches, pick-and-place, queueing, preemption, e-stops, bad
# messages); summary in out/soak/soak_summary.{json,md}; exit 1 when an invariant fails.
DURATION ?= 3600
soak: build
	bash tests/integration/netns_run.sh $(VPY) tests/integration/soak.py --duration $(DURATION) \
	  --bin-dir $(BUILD)/cpp/apps/rt --lcm-py $(BUILD)/generated/python --out $(ROOT)/out/soak

# The full D1 corpus (53,755 trajectories, seed 0).
corpus-full: $(STAMPS)/venv
	$(VPY) -m pathformer.cli corpus --n 53755 --seed 0 --workers 2 --out data/corpus-53755-s0 --force

clean:
	rm -rf $(BUILD) $(ASAN_BUILD) $(FUZZ_BUILD) $(STAMPS)
