# randpol: the two commands of the README, and the build they share.
#   make run   - set up (build) and run the main job, ending with its result table
#   make test  - every test, in release mode

CARGO ?= cargo
RUN_DIR ?= runs/main-$(shell date +%Y%m%d-%H%M%S)

.PHONY: setup build run test bench lint

# MuJoCo 3.17.0 and the figures' font into third_party/ (idempotent; see
# scripts/setup-mujoco.sh and scripts/setup-fonts.sh).
setup:
	./scripts/setup-mujoco.sh
	./scripts/setup-fonts.sh

build: setup
	$(CARGO) build --release --locked

run: build
	./target/release/randpol train --preset pendulum-randpol --out $(RUN_DIR)

test: setup
	$(CARGO) test --release --locked --workspace

bench: build
	./target/release/randpol bench learn

lint:
	$(CARGO) fmt --all --check
	$(CARGO) clippy --release --workspace --all-targets -- -D warnings
