# reorient: the two front-door commands are `make run` and `make test`.
BUILD ?= build
JOBS ?= $(shell nproc)
HOST ?= 127.0.0.1
PORT ?= 8080
DATA ?= data
# where `reorient run --out` puts command-line runs: server jobs may read their files too
RUNS ?= runs

.PHONY: all setup configure build run test bench clean

all: build

setup:
	@scripts/setup.sh

$(BUILD)/CMakeCache.txt: CMakeLists.txt
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release

configure: setup $(BUILD)/CMakeCache.txt

build: configure
	cmake --build $(BUILD) -j $(JOBS)
	npm --prefix web run build --silent

run: build
	mkdir -p $(RUNS)
	$(BUILD)/reorient serve --host $(HOST) --port $(PORT) --data $(DATA) --allow-path $(RUNS)

test: build
	ctest --test-dir $(BUILD) --output-on-failure -j $(JOBS)

bench: build
	$(BUILD)/reorient bench blas
	$(BUILD)/reorient bench sample

clean:
	rm -rf $(BUILD)
