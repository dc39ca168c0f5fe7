# randpol: the two commands of the README, and the build they share.
#   make run   - set up (build) and run the main job, ending with its result table
#   make test  - every test, in release mode

CARGO ?= cargo
# Expanded once, so the three steps of `make run` share one folder.
STAMP := $(shell date +%Y%m%d-%H%M%S)
RUN_DIR ?= runs/main-$(STAMP)

.PHONY: setup build run test bench lint

# MuJoCo 3.17.0, the figures' font and Cyclone DDS (the real DDS peers of
# the transport tests: 11.0.1's Python binding, and the robot's 0.10.2 from
# Debian's packages under a C peer) into third_party/ (idempotent; see
# scripts/setup-*.sh); and, as root, the system packages for rendering and
# video (Mesa's EGL software GL, ffmpeg: scripts/setup-render.sh) and for
# MPI training (Open MPI, libclang: scripts/setup-mpi.sh).
setup:
	./scripts/setup-mujoco.sh
	./scripts/setup-go2-model.sh
	./scripts/setup-fonts.sh
	./scripts/setup-cyclonedds.sh
	./scripts/setup-cyclonedds-c.sh
	./scripts/setup-unitree-sdk.sh
	./scripts/setup-render.sh
	./scripts/setup-mpi.sh

build: setup
	$(CARGO) build --release --locked

# The main job: RANDPOL itself (both networks frozen random features under
# trained linear readouts) with its authors' recipe on the flat Go2 task,
# at 256 envs, with the actuator randomization that readies it for the
# robot (go2-flat-randpol-transfer: it walks after 2.8-4.6M env steps),
# then its evaluation on the fixed command grid and the report (tables,
# figures, and a clip of the policy walking).
run: build
	./target/release/randpol train --preset go2-flat-randpol-transfer --out $(RUN_DIR)
	./target/release/randpol eval $(RUN_DIR)
	./target/release/randpol report $(RUN_DIR) --out $(RUN_DIR)/report

# The whole suite without the `mpi` feature (the build everyone gets),
# then the MPI tests against the system's Open MPI with it (mpirun -np 2
# and 3), where the machine has MPI.
# --workspace, so the dependencies' features are those of the first
# command's build and only the mpi crates and those above randpol-mpi
# build (randpol-go2's Cargo.toml gives syn bindgen's features for that).
MPI_FEATURES := --workspace --features randpol/mpi,randpol-mpi/mpi

test: setup
	$(CARGO) test --release --locked --workspace
	@if ./scripts/have-mpi.sh; then \
		echo "$(CARGO) test --release --locked $(MPI_FEATURES) --test mpi --test collectives"; \
		$(CARGO) test --release --locked $(MPI_FEATURES) --test mpi --test collectives; \
	else \
		echo "make test: skipping the MPI tests: missing $$(./scripts/have-mpi.sh --missing) (scripts/setup-mpi.sh installs them as root)"; \
	fi

bench: build
	./target/release/randpol bench learn

lint:
	$(CARGO) fmt --all --check
	$(CARGO) clippy --release --workspace --all-targets -- -D warnings
	if ./scripts/have-mpi.sh; then $(CARGO) clippy --release $(MPI_FEATURES) --all-targets -- -D warnings; fi
