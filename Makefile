# The two commands of snowsph: `make run` and `make test`. Both install missing Debian packages first.
BUILD ?= build
JOBS  ?= 2
SCENE ?= scenes/dambreak-3d.json
HOST  ?= 127.0.0.1
PORT  ?= 8080
DATA  ?= var
CMAKE_FLAGS ?=

.PHONY: all deps browser-deps configure build test run demo bench clean

all: build

deps:
	@bash .ci/deps

# Release with assertions: -O3 but NDEBUG left undefined (CMakeLists.txt sets it), warnings on.
configure: deps
	@cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release $(CMAKE_FLAGS) >/dev/null

build: configure
	@cmake --build $(BUILD) -j$(JOBS)

# The browser test (tests/browser) needs chromium, node and npm (Debian) and playwright-core (npm registry, pinned by
# tests/browser/package-lock.json; it downloads no browser). Reinstalled when the lock file changes.
browser-deps:
	@bash .ci/deps browser
	@$(MAKE) --no-print-directory tests/browser/node_modules/.package-lock.json

tests/browser/node_modules/.package-lock.json: tests/browser/package-lock.json
	@cd tests/browser && PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1 npm ci --no-audit --no-fund --loglevel=error
	@touch $@

test: browser-deps build
	@cd $(BUILD) && ctest --output-on-failure -j$(JOBS)

# The job service and its page (docs/api.md); Ctrl-C stops it and keeps the queue in $(DATA)/.
run: configure
	@cmake --build $(BUILD) -j$(JOBS) --target snowsph
	@echo "snowsph: open http://$(HOST):$(PORT)/ (API: http://$(HOST):$(PORT)/api); Ctrl-C stops the service"
	@$(BUILD)/service/snowsph serve --host $(HOST) --port $(PORT) --data $(DATA)

# One scene on the command line, outputs in out/demo (open out/demo/frames.pvd in ParaView).
demo: build
	@$(BUILD)/service/snowsph run $(SCENE) --out out/demo

bench: build
	@$(BUILD)/service/snowsph bench

clean:
	@rm -rf $(BUILD)
