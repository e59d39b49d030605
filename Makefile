# The two commands of the README: `make run` and `make test`. Everything else is a
# target you can run locally too (CI runs `make test`, nothing more).
BUILD     ?= build
BUILD_TYPE ?= Release
PYTHON    ?= /usr/bin/python3
REACH_DATA_DIR ?= $(abspath ../shared/data)
export REACH_DATA_DIR
CTEST_ARGS ?=

.PHONY: all deps configure build test run eval bench golden clean help

all: build

help:
	@echo "make run     install what is missing, build, run the main program on its defaults"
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

# Until the server exists (issue 6), the main program's default is the offline
# evaluation of the shared real-EEG data set with the authors' CCA protocol.
run: build
	$(BUILD)/bin/reach eval --dataset $(REACH_DATA_DIR)/ssvep-exo-kalunga2016 --protocol lin2007

bench: build
	@PYTHON=$(PYTHON) BUILD=$(BUILD) scripts/run-bench

golden:
	$(PYTHON) scripts/gen_golden.py tests/golden
	$(PYTHON) scripts/gen_golden_gmm.py > tests/golden/gmm.json

clean:
	rm -rf $(BUILD)
