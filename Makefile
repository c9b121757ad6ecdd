# pointcal entry points. Each one does its whole set-up on a fresh Debian 12
# machine: install the Debian packages, configure, build with -j2.
BUILD ?= build
SAN_BUILD ?= build-asan
FUZZ_BUILD ?= build-fuzz
FUZZ_SECONDS ?= 600
FUZZ_CMAKE_FLAGS ?=
JOBS ?= 2
# RelWithDebInfo's -O2 with -g1 instead of -g: line tables and function
# names (backtraces, perf, sanitizers) without the full debug info, which is
# about 30 % of a test file's compile time and most of its link; the code is
# the same (-g never changes code generation). For full debug info:
# make CMAKE_FLAGS=-DCMAKE_BUILD_TYPE=RelWithDebInfo (in a fresh BUILD).
# g++ with LLVM's linker lld, which links the 84 test programs in a fifth of
# GNU ld's time. clang++ compiles 10 % faster but its code renders the
# simulated camera frames 1.8 times slower, which the tests spend more on
# (docs/PERFORMANCE.md, "Build and test time"). In a fresh BUILD:
# make CXX_COMPILER=clang++ C_COMPILER=clang, or LINKER=bfd for GNU ld.
CXX_COMPILER ?= g++
C_COMPILER ?= gcc
LINKER ?= lld
CMAKE_FLAGS ?= -DCMAKE_CXX_COMPILER=$(CXX_COMPILER) -DCMAKE_C_COMPILER=$(C_COMPILER) \
               -DCMAKE_EXE_LINKER_FLAGS=-fuse-ld=$(LINKER) \
               -DCMAKE_BUILD_TYPE=RelWithDebInfo "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O2 -g1 -DNDEBUG" \
               "-DCMAKE_C_FLAGS_RELWITHDEBINFO=-O2 -g1 -DNDEBUG"
# The sanitizer pass (make sanitize; CI runs it after make test): the unit tests under AddressSanitizer (with
# LeakSanitizer) and UndefinedBehaviorSanitizer, in their own build
# directory. Debug keeps assertions (Eigen's bounds checks among them); -O1
# without -g keeps compile time and disk down, and the reports still name
# the functions (no line numbers). No benchmarks.
SAN_FLAGS ?= -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_FLAGS_DEBUG=-O1 -DCMAKE_C_FLAGS_DEBUG=-O1 \
             -DPOINTCAL_SANITIZE=ON -DPOINTCAL_BUILD_BENCH=OFF
# Any report fails the test that triggered it (UBSan halts, ASan and LSan
# exit non-zero). Tests labelled no_sanitizer are skipped (tests/CMakeLists.txt says why).
SAN_ENV = ASAN_OPTIONS=detect_leaks=1:check_initialization_order=1:strict_string_checks=1 \
          UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
          LSAN_OPTIONS=suppressions=$(CURDIR)/tests/sanitizers/lsan.supp

.PHONY: all deps configure build demo test sanitize bench fuzz fuzz-build clean print-cmake-flags

all: build

deps:
	@bash scripts/install-deps.sh

# CMAKE_FLAGS one argument per line, for scripts/build-profile.sh.
print-cmake-flags:
	@printf '%s\n' $(CMAKE_FLAGS)

$(BUILD)/CMakeCache.txt: | deps
	cmake -S . -B $(BUILD) $(CMAKE_FLAGS)

configure: deps $(BUILD)/CMakeCache.txt

build: configure
	cmake --build $(BUILD) -j$(JOBS)

demo: build
	$(BUILD)/app/pointcal demo --out $(BUILD)/demo

$(SAN_BUILD)/CMakeCache.txt: | deps
	cmake -S . -B $(SAN_BUILD) $(SAN_FLAGS)

# The unit tests once, built and run with the sanitizers.
sanitize: deps $(SAN_BUILD)/CMakeCache.txt
	cmake --build $(SAN_BUILD) -j$(JOBS)
	cd $(SAN_BUILD) && $(SAN_ENV) ctest --output-on-failure -j$(JOBS) -LE no_sanitizer

# Every test, in build/: builds what ctest runs (the test executables,
# pointcal, peers_pointcal; not the benchmarks) and runs it. The sanitizer
# pass is `make sanitize`, which CI (.ci/run) runs after this.
test: configure
	cmake --build $(BUILD) -j$(JOBS) --target pointcal_test_programs
	cd $(BUILD) && ctest --output-on-failure -j$(JOBS)

bench: build
	@for b in $(BUILD)/bench/bench_*; do echo "== $$b"; $$b; done

# libFuzzer harnesses (tests/fuzz) in their own clang build with ASan and
# UBSan, then each run for FUZZ_SECONDS, one at a time (one core). Not part of
# `make test`; crashing inputs go to tests/fuzz-regressions/ (test_fuzz_regressions).
fuzz-build: deps
	cmake -S . -B $(FUZZ_BUILD) -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_C_COMPILER=clang \
	  -DCMAKE_CXX_COMPILER=clang++ -DPOINTCAL_FUZZ=ON $(FUZZ_CMAKE_FLAGS)
	cmake --build $(FUZZ_BUILD) -j$(JOBS) --target fuzz_harnesses

fuzz: fuzz-build
	bash scripts/run-fuzzers.sh $(FUZZ_BUILD) $(FUZZ_SECONDS)

clean:
	rm -rf $(BUILD) $(SAN_BUILD) $(FUZZ_BUILD)
