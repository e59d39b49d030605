# The two commands of the README: `make run` and `make test`. Everything else is a
SHELL := /bin/bash
# target you can run locally too (CI runs `make test`, nothing more).
BUILD     ?= build
BUILD_TYPE ?= Release
PYTHON    ?= /usr/bin/python3
REACH_DATA_DIR ?= $(abspath ../shared/data)
export REACH_DATA_DIR
CTEST_ARGS ?=

.PHONY: all deps configure build test run eval bench golden paper-check e2e soak cluster-soak clean help asan-test tsan-test fuzz sanitize-smoke sanitize-build sanitize-run

all: build

help:
	@echo "make run     install what is missing, build, start the service on 127.0.0.1:8080"
	@echo "make eval    the offline evaluation of the shared real-EEG data set"
	@echo "make test    install, build, run every test (CTEST_ARGS='-L unit' for a subset)"
	@echo "make bench   benchmarks, printed as 'name: value unit'"
	@echo "make e2e     the browser tests (screenshots in build/e2e-screenshots)"
	@echo "make soak    30 minutes of mixed load on one server (REACH_SOAK_MINUTES)"
	@echo "make cluster-soak  two servers on one PostgreSQL, restarted mid-session: steps lost, memory"
	@echo "make golden  regenerate the scipy and scikit-learn reference values in tests/golden/"
	@echo "make asan-test / tsan-test  the tests under ASan+UBSan / TSan (build-asan, build-tsan)"
	@echo "make sanitize-smoke  the sanitizer subset that make test runs last"
	@echo "make fuzz    the libFuzzer targets, FUZZ_SECONDS each (default 20; build-fuzz, clang-14)"

deps:
	@scripts/install-deps

configure: deps
	@cmake -S . -B $(BUILD) -G Ninja -DCMAKE_BUILD_TYPE=$(BUILD_TYPE) >/dev/null

build: configure
	@cmake --build $(BUILD)

# Every phase timed (scripts/make-test prints the times at the end).
test:
	@BUILD=$(BUILD) BUILD_TYPE=$(BUILD_TYPE) CTEST_ARGS="$(CTEST_ARGS)" scripts/make-test

# The sanitizer subset that `make test` runs: under ASan+UBSan the code that parses what comes
# from outside or does the arithmetic (core, recording readers and the biosig precheck, the
# store, calibration, HTTP parsing, the real-data online decoder, the virtual subject, the
# study's statistics and figures: the full run found two use-after-frees there); under TSan the
# threaded store writer and the EEG sources. Only these targets are built under the
# sanitizers. The full runs: `make asan-test` / `make tsan-test`.
# Leaks of third-party libraries that are theirs to keep (tests/lsan.supp says which and why).
LSAN_OPTIONS := suppressions=$(CURDIR)/tests/lsan.supp:print_suppressions=0
# Longest first: scripts/sanitize-run runs them two at a time.
ASAN_SMOKE := test_study test_core test_db_store test_db_writer test_online_exo test_virtual_subject test_calib_model test_net_http test_eeg test_biosig_precheck
TSAN_SMOKE := test_db_writer test_eeg_sources
sanitize-smoke: sanitize-build
	@$(MAKE) --no-print-directory sanitize-run

sanitize-build: deps
	@cmake --preset asan >/dev/null
	@cmake --build build-asan -j2 --target $(ASAN_SMOKE)
	@cmake --preset tsan >/dev/null
	@cmake --build build-tsan -j2 --target $(TSAN_SMOKE)

sanitize-run:
	@scripts/sanitize-run "$(ASAN_SMOKE)" "$(TSAN_SMOKE)" $(CURDIR)/tests/lsan.supp

# The service on its embedded defaults: 127.0.0.1:8080, var/reach.db, virtual subjects,
# the simulated arm, the web client of the build. SERVE_ARGS adds flags (--port 0, ...).
SERVE_ARGS ?=
run: build
	$(BUILD)/bin/reach serve $(SERVE_ARGS)

# The offline evaluation of the shared real-EEG data set with the authors' CCA protocol.
eval: build
	$(BUILD)/bin/reach eval --dataset $(REACH_DATA_DIR)/ssvep-exo-kalunga2016 --protocol lin2007

# The browser tests alone (Chromium headless; screenshots in $(BUILD)/e2e-screenshots).
e2e: build
	ctest --test-dir $(BUILD) --output-on-failure -L e2e

# 30 minutes of mixed load on one server, memory and latency each minute.
soak: build
	@$(PYTHON) bench/service_soak.py $(BUILD)/bin/reach

# Two servers on one PostgreSQL database, realtime sessions on both, PostgreSQL restarted in the
# middle: steps the clients saw that the store lacks, and each server's memory before and after.
cluster-soak: build
	@REACH_CLUSTER_RESTART=1 $(PYTHON) bench/cluster_load.py $(BUILD)/bin/reach

bench: build
	@PYTHON=$(PYTHON) BUILD=$(BUILD) scripts/run-bench

golden:
	$(PYTHON) scripts/gen_golden.py tests/golden
	$(PYTHON) scripts/gen_golden_gmm.py > tests/golden/gmm.json
	$(PYTHON) scripts/gen_golden_anova.py

# The paper's orderings on a small virtual cohort. Not part of `make test`: on
# today's virtual subjects three of its four checks fail (see README, Status), and a test
# that is red by design would hide every other result. It prints what it measured.
paper-check: build
	$(BUILD)/bin/test_study_cohort

# Sanitizer runs: the unit and integration tests, without the slow ones, the
# browser e2e and the Python-driven service tests (SAN_CTEST_ARGS overrides the selection,
# e.g. SAN_CTEST_ARGS='-L unit'). Any sanitizer report fails the test that printed it.
SAN_CTEST_ARGS ?= -L 'unit|integration' -LE 'slow|e2e' -E '^service[.]'
asan-test: deps
	@cmake --preset asan >/dev/null
	@cmake --build build-asan -j2
	ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 LSAN_OPTIONS=$(LSAN_OPTIONS) UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
	  ctest --test-dir build-asan --output-on-failure -j2 $(SAN_CTEST_ARGS)

tsan-test: deps
	@cmake --preset tsan >/dev/null
	@cmake --build build-tsan -j2
	TSAN_OPTIONS=halt_on_error=1:second_deadlock_stack=1 \
	  ctest --test-dir build-tsan --output-on-failure -j2 $(SAN_CTEST_ARGS)

# libFuzzer targets for FUZZ_SECONDS each, from tests/fuzz/corpus.
FUZZ_SECONDS ?= 20
fuzz: deps
	FUZZ_SECONDS=$(FUZZ_SECONDS) scripts/run-fuzz

clean:
	rm -rf $(BUILD)
