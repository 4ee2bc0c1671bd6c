# The README's commands: `make demo` runs a demo end to end, `make test` passes the tests.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
DEMO ?= granular
FRAMES ?= 240

.PHONY: setup demo test bench peers images gallery report vulkan clean

setup: $(STAMP) vulkan

$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip 'setuptools>=77'
	$(BIN)/pip install -q -e '.[test,usd,plot,ray]'
	touch $(STAMP)

# GGUI needs a Vulkan driver; Mesa's software one (lavapipe) serves on machines without a GPU.
vulkan:
	@if ls /usr/share/vulkan/icd.d/*.json >/dev/null 2>&1 || ls /etc/vulkan/icd.d/*.json >/dev/null 2>&1; then \
		true; \
	elif [ "$$(id -u)" = "0" ] && command -v apt-get >/dev/null; then \
		echo "installing Mesa's software Vulkan (mesa-vulkan-drivers)"; \
		apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq mesa-vulkan-drivers >/dev/null; \
	else \
		echo "No Vulkan driver found; rendering needs one. Run: sudo apt-get install -y mesa-vulkan-drivers"; \
	fi

demo: setup
	$(BIN)/unified run $(DEMO) --headless --frames $(FRAMES) --video out/$(DEMO).mp4 --out out/$(DEMO)_frames --stats out/$(DEMO).jsonl --check

# Two pytest processes at once on a 2-core machine (tests/run_shards.py; -j 1: one).
test: setup
	$(BIN)/python tests/run_shards.py -q

# The README's image: frame 90 of the showcase.
images: setup
	$(BIN)/unified run unified --headless --frames 90 --out out/images/unified --res 960x540
	cp out/images/unified/frame_00089.png docs/images/unified.png

# docs/gallery.md: every demo's early, middle and last frames and its cost (about 10 min).
gallery: setup
	$(BIN)/python benchmarks/gallery.py

report: setup
	$(BIN)/unified report

bench: setup
	$(BIN)/python benchmarks/bench_granular.py --write
	$(BIN)/python benchmarks/bench_cloth.py --write
	$(BIN)/python benchmarks/bench_fluid.py --write
	$(BIN)/python benchmarks/bench_rigid.py --write
	$(BIN)/python benchmarks/bench_rods.py --write
	$(BIN)/python benchmarks/bench_launch.py --write
	$(BIN)/python benchmarks/bench_capture.py --write
	$(BIN)/python benchmarks/bench_render.py --write
	$(BIN)/python benchmarks/bench_demos.py --write
	$(BIN)/python benchmarks/bench_parallel.py --write
	$(BIN)/python benchmarks/bench_first_frame.py --write
	$(BIN)/python benchmarks/bench_deep_water.py --write
	$(BIN)/python benchmarks/bench_deep_water.py --warm 0 --write
	$(BIN)/python benchmarks/bench_sound.py --write
	$(BIN)/python benchmarks/bench_mpm.py --write
	$(BIN)/python benchmarks/energy_audit.py --write
	$(BIN)/python benchmarks/rigid_momentum.py --write
	$(BIN)/python benchmarks/bench_peers.py --write

# The peers' venvs for bench_peers.py (../shared/peers/README.md): optional, outside git.
peers:
	$(PY) -m venv .peers/.venv-pypbd && .peers/.venv-pypbd/bin/pip install -q pyPBD==2.2.2 numpy
	$(PY) -m venv .peers/.venv-warpsim && .peers/.venv-warpsim/bin/pip install -q warp-lang==1.9.1 numpy

clean:
	rm -rf $(VENV) out .pytest_cache
