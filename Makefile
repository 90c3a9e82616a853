# Thin wrapper over CMake (the build truth). On a fresh Debian 12 machine
# `make test` and `make demo` do all the set-up themselves (deps -> build -> run).
#   make deps      install missing Debian packages (apt-get, via sudo when not root)
#   make build     Release build into build/ (PORTABLE=1: generic x86-64; SANITIZE=1: ASan+UBSan)
#   make test      build and run the GoogleTest suite (ctest)
#   make demo      the main job on simulated data: Source Only vs LSF across simulated sensors
#   make demo-single  the single-domain SECOND-IoU demo (kitti-like, train / test / pictures)
#   make experiments  the paper's cross-sensor tables and Fig. 4 (data/experiments/; about a day on 2 cores)
#   make bench     the benchmarks (lsf bench ...; JSON in output/bench/); bench-deps adds the PyTorch peer
#   make install   install lsf, headers and data under PREFIX (default /usr/local)
#   make clean     remove build trees
SHELL     := /bin/bash
JOBS      ?= $(shell nproc)
PREFIX    ?= /usr/local
BUILD_DIR ?= build
CMAKE_FLAGS :=
ifeq ($(PORTABLE),1)
  CMAKE_FLAGS += -DLSF_NATIVE=OFF
endif
ifeq ($(SANITIZE),1)
  BUILD_DIR   := build-sanitize
  CMAKE_FLAGS += -DLSF_SANITIZE=ON -DCMAKE_BUILD_TYPE=RelWithDebInfo
else
  CMAKE_FLAGS += -DCMAKE_BUILD_TYPE=Release
endif

DEB_PACKAGES := cmake g++ make pkg-config libeigen3-dev libdnnl-dev libgtest-dev \
                libyaml-cpp-dev libpng-dev libcairo2-dev zlib1g-dev
SUDO := $(shell [ "$$(id -u)" = 0 ] || echo sudo)

.PHONY: all deps bench-deps build test demo demo-single experiments bench install clean
# Optional: the PyTorch peers of the benchmarks (Debian's torch, tuned with OpenBLAS; docs/performance.md).
BENCH_PACKAGES := python3-torch python3-numpy libopenblas0-pthread

all: build

deps:
	@missing=""; for p in $(DEB_PACKAGES); do \
	  dpkg-query -W -f='$${Status}' $$p 2>/dev/null | grep -q "install ok installed" || missing="$$missing $$p"; \
	done; \
	if [ -n "$$missing" ]; then \
	  echo "deps: installing$$missing"; \
	  $(SUDO) apt-get update -qq && DEBIAN_FRONTEND=noninteractive $(SUDO) apt-get install -y -qq $$missing; \
	else echo "deps: all Debian packages present"; fi

$(BUILD_DIR)/CMakeCache.txt:
	cmake -S . -B $(BUILD_DIR) $(CMAKE_FLAGS)

build: deps
	cmake -S . -B $(BUILD_DIR) $(CMAKE_FLAGS) > /dev/null
	cmake --build $(BUILD_DIR) -j $(JOBS)

# Sanitized runs: leaks that third-party libraries keep until exit (tools/lsan_suppressions.txt)
# do not fail a test; the variable reaches every test and every lsf child a test starts.
ifeq ($(SANITIZE),1)
  TEST_ENV := LSAN_OPTIONS=suppressions=$(CURDIR)/tools/lsan_suppressions.txt
endif
test: build
	cd $(BUILD_DIR) && $(TEST_ENV) ctest --output-on-failure -j $(JOBS) --timeout 600

demo: build
	./tools/demo.sh $(BUILD_DIR)/bin/lsf

demo-single: build
	./tools/demo_single_domain.sh $(BUILD_DIR)/bin/lsf

# The full plans of docs/experiments.md, resumable: re-running continues where it stopped.
EXPERIMENTS ?= table2_second_iou table2_pv_rcnn table4_st3d fig4_beams table3_ablation
experiments: build
	for p in $(EXPERIMENTS); do \
	  OMP_WAIT_POLICY=$${OMP_WAIT_POLICY:-passive} $(BUILD_DIR)/bin/lsf experiment \
	    --plan data/experiments/$$p.yaml --out output/experiments/$$p || exit 1; \
	done

bench-deps:
	@missing=""; for p in $(BENCH_PACKAGES); do \
	  dpkg-query -W -f='$${Status}' $$p 2>/dev/null | grep -q "install ok installed" || missing="$$missing $$p"; \
	done; \
	if [ -n "$$missing" ]; then \
	  $(SUDO) apt-get update -qq && DEBIAN_FRONTEND=noninteractive $(SUDO) apt-get install -y -qq $$missing; fi

bench: build bench-deps
	mkdir -p output/bench
	$(BUILD_DIR)/bin/lsf bench ops --json output/bench/ops.json
	$(BUILD_DIR)/bin/lsf bench sparse --json output/bench/sparse.json
	$(BUILD_DIR)/bin/lsf bench detector --cfg data/cfgs/kitti_models/second.yaml --json output/bench/detector.json
	$(BUILD_DIR)/bin/lsf bench eval
	$(BUILD_DIR)/bin/lsf bench beams

install: build
	cmake --install $(BUILD_DIR) --prefix $(PREFIX)

clean:
	rm -rf build build-sanitize
