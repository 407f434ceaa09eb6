# drystack: the two commands of the README, plus the long runs.
SHELL := /bin/bash
export PATH := $(HOME)/.cargo/bin:$(PATH)
CARGO ?= cargo

.PHONY: all deps demo test build fmt clippy header bench clean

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
	$(CARGO) test

## Regenerate include/drystack.h from src/capi with cbindgen.
header:
	DRYSTACK_BLESS_HEADER=1 $(CARGO) test --test header

## Benchmarks (tables, not assertions).
bench: deps
	$(CARGO) run --release --quiet -- bench physics

clean:
	$(CARGO) clean
