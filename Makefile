# The two commands of snowsph: `make run` and `make test`. Both install missing Debian packages first.
BUILD ?= build
JOBS  ?= 2
SCENE ?= scenes/dambreak-3d.json
CMAKE_FLAGS ?=

.PHONY: all deps configure build test run bench clean

all: build

deps:
	@bash .ci/deps

# Release with assertions: -O3 but NDEBUG left undefined (CMakeLists.txt sets it), warnings on.
configure: deps
	@cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release $(CMAKE_FLAGS) >/dev/null

build: configure
	@cmake --build $(BUILD) -j$(JOBS)

test: build
	@cd $(BUILD) && ctest --output-on-failure -j$(JOBS)

run: build
	@$(BUILD)/service/snowsph run $(SCENE) --out out/demo

bench: build
	@$(BUILD)/service/snowsph bench

clean:
	@rm -rf $(BUILD)
