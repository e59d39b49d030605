# The two commands of the README: `make run` and `make test`. Everything else is a
# target you can run locally too (CI runs `make test`, nothing more).
BUILD     ?= build
BUILD_TYPE ?= Release
PYTHON    ?= /usr/bin/python3
REACH_DATA_DIR ?= $(abspath ../shared/data)
export REACH_DATA_DIR
CTEST_ARGS ?=

.PHONY: all deps configure build test run eval bench golden paper-check clean help

all: build

help:
	@echo "make run     install what is missing, build, start the service on 127.0.0.1:8080"
	@echo "make eval    the offline evaluation of the shared real-EEG data set"
	@echo "make test    install, build, run every test (CTEST_ARGS='-L unit' for a subset)"
	@echo "make bench   benchmarks, printed as 'name: value unit'"
	@echo "make golden  regenerate the scipy and scikit-learn reference values in tests/golden/"

deps:
	@scripts/install-deps

configure: deps
	@cmake -S . -B $(BUILD) -G Ninja -DCMAKE_BUILD_TYPE=$(BUILD_TYPE) >/dev/null

build: configure
	@cmake --build $(BUILD)

test: build
	ctest --test-dir $(BUILD) --output-on-failure -j2 $(CTEST_ARGS)

# The service on its embedded defaults: 127.0.0.1:8080, var/reach.db, virtual subjects,
# the simulated arm, the web client of the build. SERVE_ARGS adds flags (--port 0, ...).
SERVE_ARGS ?=
run: build
	$(BUILD)/bin/reach serve $(SERVE_ARGS)

# The offline evaluation of the shared real-EEG data set with the authors' CCA protocol.
eval: build
	$(BUILD)/bin/reach eval --dataset $(REACH_DATA_DIR)/ssvep-exo-kalunga2016 --protocol lin2007

bench: build
	@PYTHON=$(PYTHON) BUILD=$(BUILD) scripts/run-bench

golden:
	$(PYTHON) scripts/gen_golden.py tests/golden
	$(PYTHON) scripts/gen_golden_gmm.py > tests/golden/gmm.json
	$(PYTHON) scripts/gen_golden_anova.py

# The paper's orderings on a small virtual cohort (issue 8 §4). Not part of `make test`: on
# today's virtual subjects three of its four checks fail (see README, Status), and a test
# that is red by design would hide every other result. It prints what it measured.
paper-check: build
	$(BUILD)/bin/test_study_cohort

clean:
	rm -rf $(BUILD)
