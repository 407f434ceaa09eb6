# drystack: the two commands of the README, plus the long runs.
SHELL := /bin/bash
export PATH := $(HOME)/.cargo/bin:$(PATH)
CARGO ?= cargo

.PHONY: all deps demo test test-python test-ray ray-env bench-python python build fmt clippy header bench bench-noise eval train train-v2 v2-snapshot imitation-levers levers install clean wheel test-wheel

all: build

deps:
	@./scripts/install-deps.sh

build: deps
	$(CARGO) build --release

## make demo: the main job on an embedded default.
demo: deps
	$(CARGO) run --release --quiet -- demo

## make test: formatting, lints and every test (unit, parity, header, ffi).
test: deps
	$(CARGO) fmt --check
	$(CARGO) clippy --all-targets -- -D warnings
	RUSTDOCFLAGS="-D warnings" $(CARGO) doc --no-deps
	$(CARGO) test
	$(MAKE) test-python

## The Python package (python/): a virtual environment with pinned tools.
VENV ?= .venv
$(VENV)/.pinned: python/requirements-dev.txt
	python3 -m venv $(VENV)
	$(VENV)/bin/pip install --quiet --disable-pip-version-check -r python/requirements-dev.txt
	touch $@

## make python: an abi3 wheel in target/wheels, installed into $(VENV).
python: deps $(VENV)/.pinned
	$(VENV)/bin/maturin build --release --strip --auditwheel skip -m python/Cargo.toml \
		-i $(VENV)/bin/python --out target/wheels
	$(VENV)/bin/pip install --quiet --force-reinstall --no-deps target/wheels/drystack-*-abi3-*.whl

## make wheel: a manylinux wheel in dist/ that carries Bullet's double-precision
## libraries (Debian's -float64 ones, copied in by maturin's auditwheel repair and
## patched with patchelf from PyPI), tagged with the lowest manylinux policy its
## symbols allow; pinned, so that a rise fails the build.
WHEEL_POLICY ?= manylinux_2_34
wheel: deps $(VENV)/.pinned
	@# maturin's repair patches the library in place, and its copy is a hard link to
	@# cargo's: remove both so that cargo links a fresh one.
	rm -f target/maturin/lib_drystack.so target/release/lib_drystack.so target/release/deps/lib_drystack.so
	PATH=$(abspath $(VENV))/bin:$$PATH $(VENV)/bin/maturin build --release --strip \
		--auditwheel repair --compatibility $(WHEEL_POLICY) \
		-m python/Cargo.toml -i $(VENV)/bin/python --out dist

## make test-wheel: the wheel installed in a fresh venv with the system's Bullet
## hidden (a private mount namespace), its episodes against the command line's.
test-wheel: wheel build
	./scripts/test-wheel.sh

## make test-python: the package built (dev profile) into $(VENV), clippy on its core, ruff
## (lint and format), mypy --strict on python/drystack, stubtest of the stubs against the
## compiled core, and pytest.
test-python: deps $(VENV)/.pinned
	$(CARGO) clippy -p drystack-python -- -D warnings
	$(CARGO) build
	VIRTUAL_ENV=$(abspath $(VENV)) PATH=$(abspath $(VENV))/bin:$$PATH \
		$(VENV)/bin/maturin develop --quiet -m python/Cargo.toml
	cd python && ../$(VENV)/bin/ruff check drystack tests && ../$(VENV)/bin/ruff format --check drystack tests
	cd python && ../$(VENV)/bin/mypy
	cd python && ../$(VENV)/bin/python -m mypy.stubtest --allowlist stubtest-allowlist.txt drystack._drystack
	cd python && DRYSTACK_LIB=$(abspath target/debug/libdrystack.so) ../$(VENV)/bin/pytest -q tests

## make test-ray: the Ray suite (python/tests_ray: drystack.ray against the command line,
## the RLlib and Stable-Baselines3 examples) and the main Python suite, on the release
## build, in $(VENV_RAY) with Ray, RLlib, torch and SB3 pinned (python/requirements-ray.txt;
## several GB, so not part of make test).
VENV_RAY ?= .venv-ray
$(VENV_RAY)/.pinned: python/requirements-ray.txt
	python3 -m venv $(VENV_RAY)
	$(VENV_RAY)/bin/pip install --quiet --disable-pip-version-check -r python/requirements-ray.txt
	touch $@

ray-env: deps $(VENV_RAY)/.pinned
	$(CARGO) build --release
	VIRTUAL_ENV=$(abspath $(VENV_RAY)) PATH=$(abspath $(VENV_RAY))/bin:$$PATH \
		$(VENV_RAY)/bin/maturin develop --release --quiet -m python/Cargo.toml

test-ray: ray-env
	cd python && DRYSTACK_BIN=$(abspath target/release/drystack) \
		DRYSTACK_LIB=$(abspath target/release/libdrystack.so) ../$(VENV_RAY)/bin/pytest -q tests tests_ray

## make bench-python: the Python step against the Rust step, two threads against one,
## and drystack.ray with 1 and 2 workers (python/bench/bench_python.py).
bench-python: ray-env
	cd python && ../$(VENV_RAY)/bin/python bench/bench_python.py

## Regenerate include/drystack.h from src/capi with cbindgen.
header:
	DRYSTACK_BLESS_HEADER=1 $(CARGO) test --test it header::checked_in_header

## Benchmarks (tables, not assertions).
bench: deps
	$(CARGO) run --release --quiet -- bench physics
	$(CARGO) run --release --quiet -- bench rocks
	$(CARGO) run --release --quiet -- bench env
	$(CARGO) run --release --quiet -- bench policy
	$(CARGO) run --release --quiet -- bench qnet
	$(CARGO) run --release --quiet -- bench qnet --hw 64 --ow 16 --f 8
	$(CARGO) run --release --quiet -- bench train
	$(CARGO) run --release --quiet -- bench capi

## make bench-noise: the policies against a robot's placement error (cross-correlation,
## lookahead, lookahead-robust, lookahead-learned at 0, 4, 8 and 16 mm with 0, 2, 3 and 6°;
## 40 held-out episodes each; 2.7 h on 2 cores), resuming into runs/noise
## (noise.md, noise.png; docs/robust.md).
bench-noise: build
	$(CARGO) run --release --quiet -- bench noise --out runs/noise

## make eval: the thesis's Table 1 for the three baselines, 100 episodes each, seed 1, on
## the held-out standard rocks, on rocks exported by `drystack generate`, and on the
## original's own rocks when ../shared/fixtures is there. Tables, CSVs and plots in eval-out/.
EVAL = $(CARGO) run --release --quiet -- evaluate --episodes 100 --seed 1 --json
eval: deps
	$(EVAL) --policy learned,random,random-goal,cross-correlation --rocks test --out eval-out/standard
	$(CARGO) run --release --quiet -- generate --irregularity 0.5:1.0:0.05 --count 50 --seed 7 --out eval-out/exported-rocks
	$(EVAL) --rocks eval-out/exported-rocks --out eval-out/exported
	@if [ -d ../shared/fixtures/rocks ]; then \
		$(EVAL) --rocks ../shared/fixtures/rocks --out eval-out/original; \
	else echo "../shared/fixtures/rocks not found: skipping the original's rocks"; fi

## make train: the cpu preset's DQN training for TRAIN_HOURS (default 2) into
## runs/cpu, continuing from its latest checkpoint when there is one.
TRAIN_HOURS ?= 2
TRAIN_DIR ?= runs/cpu
train: deps
	@if ls $(TRAIN_DIR)/checkpoints/ckpt-*.safetensors >/dev/null 2>&1; then \
		$(CARGO) run --release --quiet -- train --out $(TRAIN_DIR) --resume --save-replay --hours $(TRAIN_HOURS); \
	else \
		$(CARGO) run --release --quiet -- train --preset cpu --out $(TRAIN_DIR) --save-replay --hours $(TRAIN_HOURS); \
	fi

## make train-v2: from an empty folder to models/cpu-v2.safetensors and
## cpu-v2-value.safetensors (planner labels, imitation, a DAgger round, the value),
## resuming every stage where it stopped; runs/v2/stages.csv records each stage's
## wall time (models/cpu-v2.json). `make v2-snapshot` copies the small state (stage
## record, manifests, logs, networks, unfinished rounds' checkpoints) into
## runs/train-v2-saved/ to carry to another machine (V2_SAVED=... to resume from it).
train-v2: build
	./scripts/train-v2.sh
v2-snapshot:
	./scripts/train-v2.sh snapshot

## make imitation-levers: the study examples/studies/imitation_levers.rs: imitation
## against itself with one lever undone at a time, IMITATION_MINUTES (20) of training
## each on runs/v2/labels, 100 held-out episodes each.
IMITATION_MINUTES ?= 20
imitation-levers: build
	$(CARGO) run --release --quiet --example imitation_levers -- runs/v2/labels $(IMITATION_MINUTES) 100 1 runs/imitation-levers

## make levers: the study examples/studies/levers.rs: the cpu preset against itself
## with one lever undone at a time, LEVER_MINUTES (10) of training each, 100 held-out
## episodes each (about 90 min in all); a variant measured before is not run again.
LEVER_MINUTES ?= 10
levers: build
	$(CARGO) run --release --quiet --example levers -- $(LEVER_MINUTES) 100 1 runs/levers

## make install PREFIX=/usr/local: the shared library (with its soname), the static
## library, the header and a pkg-config file, in cargo-c's layout.
PREFIX ?= /usr/local
install: build
	./scripts/install.sh $(PREFIX) target/release

clean:
	$(CARGO) clean
