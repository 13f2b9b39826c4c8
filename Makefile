# The two commands of the README: `make demo` and `make test`. Both install what they need.
BUILD ?= build
JOBS ?= $(shell nproc)
PYTHON ?= /usr/bin/python3

.PHONY: deps build demo test bench clean

deps:
	bash scripts/install-deps.sh

build: deps
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release
	cmake --build $(BUILD) -j $(JOBS)

# Runs every scenario under scenarios/ into out/<name>/, draws the figures, prints a summary table.
demo: build
	PYTHON=$(PYTHON) bash scripts/run_demo.sh $(BUILD)/cranelab out

test: build
	ctest --test-dir $(BUILD) --output-on-failure -j $(JOBS)

bench: build
	PYTHON=$(PYTHON) bash bench/run_benchmarks.sh $(BUILD)

clean:
	rm -rf $(BUILD) out
