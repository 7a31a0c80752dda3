# pasph: the two commands a new user needs are `make run` and `make test`.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp
OUT    ?= out/pancake2d_tilted
PYTEST_ARGS ?=
# pytest-xdist workers of `make test` and `make test-all` (0: the tests in one process)
TEST_WORKERS ?= 2

.PHONY: setup setup-parallel-hdf5 run test test-all test-mpiio bench bench-asph bench-shear bench-switches bench-hdm bench-hdm3d bench-slabs bench-independent bench-hdm-transfer bench-extremes bench-memory bench-peers bench-trade bench-advise bench-blocks bench-bitwise clean

setup: $(STAMP)

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip setuptools wheel
	$(BIN)/python -m pip install -q -e '.[test]'
	touch $(STAMP)

RANKS  ?= 2

# A second environment, .venv-mpiio, with mpi4py and h5py built against the system's parallel HDF5
# (Debian: apt-get install libhdf5-openmpi-dev): snapshots on N ranks then go through MPI-IO.
PVENV := .venv-mpiio
PSTAMP := $(PVENV)/.installed-stamp
setup-parallel-hdf5: $(PSTAMP)

$(PSTAMP): pyproject.toml
	pkg-config --exists hdf5-openmpi || { echo "no parallel HDF5: apt-get install libhdf5-openmpi-dev" >&2; exit 1; }
	$(PYTHON) -m venv $(PVENV)
	$(PVENV)/bin/python -m pip install -q --upgrade pip setuptools wheel cython numpy pkgconfig
	$(PVENV)/bin/python -m pip install -q --no-binary=mpi4py mpi4py
	CC=mpicc HDF5_MPI=ON HDF5_PKGCONFIG_NAME=hdf5-openmpi $(PVENV)/bin/python -m pip install -q \
		--no-binary=h5py --no-build-isolation h5py
	$(PVENV)/bin/python -m pip install -q numba scipy pyfftw matplotlib tqdm pytest pytest-timeout swiftsimio
	$(PVENV)/bin/python -m pip install -q --no-deps -e .
	touch $(PSTAMP)

# The MPI-IO snapshot path (collective writes, swiftsimio reading them), under .venv-mpiio;
# it fails, rather than skips, when h5py there has no MPI.
test-mpiio: setup-parallel-hdf5
	PASPH_REQUIRE_MPIIO=1 $(PVENV)/bin/python -m pytest tests/mpi/test_collective_hdf5.py $(PYTEST_ARGS)

# The flagship scene: the paper's 2D tilted, shifted pancake (gas + dark matter, PM gravity, comoving)
# on $(RANKS) MPI ranks, with ASPH and its caustic switch, then with standard SPH (always-on
# viscosity), and the paper's Fig. 3 against the 1D reference solution.
run: setup
	$(BIN)/mpiexec -n $(RANKS) $(BIN)/pasph run pancake2d_tilted --force --out $(OUT)/asph
	$(BIN)/mpiexec -n $(RANKS) $(BIN)/pasph run pancake2d_tilted --force --out $(OUT)/sph \
		--set smoothing.method=sph --set viscosity.switch=monaghan
	$(BIN)/pasph plot $(OUT)/asph --compare $(OUT)/sph --output $(OUT)/fig3.png

# The fast default (about 6 minutes on 2 cores, two workers, each test file on one of them);
# `make test-all` adds the cases marked slow (minutes each).
TEST_RUN = $(BIN)/python -m pytest -n $(TEST_WORKERS) --dist loadfile
test: setup
	$(TEST_RUN) tests -m "not slow" $(PYTEST_ARGS)

test-all: setup
	$(TEST_RUN) tests $(PYTEST_ARGS)

bench: setup
	$(BIN)/python bench/run_bench.py
	$(BIN)/python bench/memory.py

# ASPH's cost per update against SPH's (2D Sod 34k, sedov2d), three interleaved pairs each, and its wall time
# per run on sod2d, sedov2d, noh2d, gresho2d and kelvin_helmholtz2d at their defaults (~10 min).
bench-asph: setup
	$(BIN)/python bench/run_bench.py --asph

# ASPH in shear (issue 23): the Gresho vortex at n_side 32, 48, 64 with SPH and ASPH, H's axis ratio against the
# particles' own arrangement over time and the v_phi error (~2 min; docs/validation.md, "ASPH in shear").
bench-shear: setup
	$(BIN)/python bench/gresho_anisotropy.py --json bench/gresho_anisotropy.json

# Every viscosity switch, SPH and ASPH, on Noh and Gresho (several minutes).
bench-switches: setup
	$(BIN)/python bench/switches.py

# The paper's 2D HDM universe on $(RANKS) ranks: ASPH and SPH, both viscosity forms, Fig. 4 and Fig. 5 (~4 min).
bench-hdm: setup
	RANKS=$(RANKS) $(BIN)/python bench/hdm.py

# The 3D HDM universe: 64^3 dark matter and 32^3 gas, SPH and ASPH, both viscosity forms, 2 ranks (~30 min).
bench-hdm3d: setup
	SCENE=hdm3d RANKS=$(RANKS) $(BIN)/python bench/hdm.py

# How far slabs go: bench-hdm3d's snapshots decomposed offline into 2..256 slabs, with costs measured here (~1 min).
bench-slabs: setup
	$(BIN)/python bench/slab_limit.py

# Memory per particle of 3D SPH and ASPH runs (marginal, two sizes) and per rank on 2 ranks (~1 min).
bench-memory: setup
	$(BIN)/python bench/memory.py

# Speed/accuracy fronts of six scenes (resolution, SPH/ASPH, kernels, switches, list upkeep), the fronts file
# `pasph advise` reads, docs/figures/trade_*.png, and advise's pick rerun (~11-20 min; PASPH_TRADE_QUICK=1: ~4).
bench-trade: setup
	$(BIN)/python bench/trade.py

# advise's extrapolation beyond the measured fronts, rerun: promised (with its ranges) against measured.
bench-advise: setup
	$(BIN)/python bench/trade.py --advise-beyond

# What block timesteps could save at most on the pancake and the HDM universe, from their global-step runs, then
# the block scheme itself against the global step on Sedov, Noh, Sod, the pancake and hdm2d (~2 + ~8 min).
bench-blocks: setup
	$(BIN)/python bench/block_potential.py
	$(BIN)/python bench/block_steps.py

# Bit-for-bit fingerprints of 34 short runs over every code path a refactor must keep (~5 min;
# docs/method.md, "The force pass"): `make bench-bitwise BEFORE=old.json` lists what differs.
bench-bitwise: setup
	$(BIN)/python bench/bitwise.py --json bench/bitwise.json $(if $(BEFORE),--compare $(BEFORE))

# Toro's tests 1-5 and Sod tubes at pressure ratios 1e3-1e10, SPH and ASPH (tests/extremes runs them smaller),
# the fuzzing at five times make test's counts, every parameter at its extremes, and a SIGKILL loop.
bench-extremes: setup
	$(BIN)/python bench/extremes.py

# The HDM transfer-function fit against CAMB (bench-only: CAMB goes in its own .venv-camb).
# cosmo3d's dark matter against JaxPM, an independent PM code (bench-only: it goes in its own .venv-jaxpm; ~5 min).
bench-independent: setup
	test -x .venv-jaxpm/bin/python || { $(PYTHON) -m venv .venv-jaxpm && .venv-jaxpm/bin/pip install -q jaxpm jax-cosmo "jax[cpu]" h5py packaging; }
	$(BIN)/python bench/independent_check.py

bench-hdm-transfer:
	test -x .venv-camb/bin/python || { $(PYTHON) -m venv .venv-camb && .venv-camb/bin/pip install -q camb numpy; }
	.venv-camb/bin/python bench/hdm_transfer.py

# PySPH (PyPI) against pasph on PySPH's Noh 2D and Sod 1D examples: updates/s and errors under one judge
# (bench-only: PySPH goes in its own .venv-pysph, an sdist build of ~13 minutes the first time).
PYSPH := .venv-pysph
bench-peers: setup $(PYSPH)/.installed-stamp
	$(BIN)/python bench/peers.py

$(PYSPH)/.installed-stamp:
	$(PYTHON) -m venv $(PYSPH)
	$(PYSPH)/bin/python -m pip install -q --upgrade pip setuptools wheel
	$(PYSPH)/bin/python -m pip install -q cython cyarray compyle pytools beaker h5py numpy mako
	$(PYSPH)/bin/python -m pip install -q --no-build-isolation pysph
	touch $@

clean:
	rm -rf out bench/results.json bench/results.md bench/switches.json bench/switches.md bench/hdm.json bench/hdm.md bench/extremes.json bench/extremes.md bench/memory.json bench/memory.md bench/peers.json bench/peers.md bench/block_steps.json bench/block_steps.md bench/bitwise.json \
		bench/trade.json bench/trade.md bench/trade_quick* .pytest_cache
