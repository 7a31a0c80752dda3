"""Block timesteps (`time.stepping = block`) against the global step, judged by the exact solutions:
where a few particles set the step (a blast into cold gas) they give the same errors at a fraction of
the particle updates; where every particle's limit is alike (the Sod tube) the same errors too; with PM
gravity, dark matter and cosmology (the tilted pancake) the same shocks."""
import pytest


def updates_of(summary):
    """The gas particle updates of a run (global steps: particles x steps)."""
    if summary["time_stepping"]["scheme"] == "block":
        return summary["time_stepping"]["particle_updates"]
    return summary["n_particles"] * summary["n_steps"]


def global_and_block(run_scenes, scene, sets):
    """The same run on global and on block steps, at once: ((summary, updates) of each)."""
    runs = run_scenes(*[(scene, sets + ["output.snapshots=2", f"time.stepping={stepping}"], stepping)
                        for stepping in ("global", "block")])
    return [(summary, updates_of(summary)) for summary, _ in runs]


# ASPH's ideal-H correction relaxes H per step of the particle's own, so cold gas on long steps relaxes
# less per unit time than on the global step: its L1 is up to ~8% higher
# ASPH's run is slow (17 s): its block-step path stays in the fast default with the Sod tube and the pancake
@pytest.mark.parametrize("method, tolerance", [("sph", 1.05), pytest.param("asph", 1.12, marks=pytest.mark.slow)])
def test_sedov_blast_on_block_steps_matches_the_global_step_at_a_third_of_the_updates(run_scenes, method,
                                                                                       tolerance):
    sets = ["initial.n_side=48", f"smoothing.method={method}"]
    (glob, glob_updates), (block, block_updates) = global_and_block(run_scenes, "sedov2d", sets)
    for field in ("rho", "v", "P"):           # L1 against the Sedov-Taylor solution
        assert block["errors"][field] <= tolerance * glob["errors"][field], field
    assert block_updates < glob_updates / 3
    stepping = block["time_stepping"]
    assert stepping["woken"] > 0 and stepping["deepest_bin"] >= 6 and stepping["below_own_limit"] == 0
    assert abs(block["conservation"]["energy"]) < 5e-3
    assert block["particle_updates_per_s"] == pytest.approx(block_updates / block["wall_s"])


# ASPH in the slow set: 1D ASPH on block steps is its own compile (15 s); the pancake's block-step tests
# keep ASPH on block steps in the default
@pytest.mark.parametrize("method", ["sph", pytest.param("asph", marks=pytest.mark.slow)])
def test_sod_tube_on_block_steps_keeps_the_global_step_error(run_scenes, method):
    (glob, _), (block, _) = global_and_block(run_scenes, "sod1d", [f"smoothing.method={method}"])
    for field in ("rho", "v", "P"):
        assert block["errors"][field] <= 1.02 * glob["errors"][field], field
    assert abs(block["conservation"]["momentum"]) < 1e-6


def test_a_checkpoint_ends_the_top_step_and_resumes_bit_for_bit(run_scene, tmp_path):
    """checkpoint_every ends a top step early (every particle synchronised at the next substep), so a top
    step longer than the checkpoint interval still checkpoints, and the resumed run equals the whole one."""
    from pasph.cli import main
    from pasph.io.snapshot import read_snapshot

    sets = ("initial.n_side=32", "time.stepping=block", "output.snapshots=2", "output.checkpoint_every=10")
    whole, whole_dir = run_scene("sedov2d", *sets, name="whole")
    plain, _ = run_scene("sedov2d", *sets[:-1], name="plain")
    assert whole["time_stepping"]["top_steps"] > plain["time_stepping"]["top_steps"]   # checkpoints ended some early
    cut_dir = tmp_path / "cut"
    args = ["run", "sedov2d", "--out", str(cut_dir), "--quiet"]
    for s in sets + ("time.max_steps=35",):
        args += ["--set", s]
    assert main(args) == 3                                     # stopped by max_steps, after its checkpoints
    checkpoints = sorted(cut_dir.glob("checkpoint_*.h5"))
    assert len(checkpoints) == 1 and 30 <= read_snapshot(checkpoints[0]).metadata["step"] <= 35
    assert main(["run", str(checkpoints[0]), "--out", str(tmp_path / "on"), "--quiet",
                 "--set", "time.max_steps=100000"]) == 0
    a, b = read_snapshot(whole_dir / "snapshot_0001.h5"), read_snapshot(tmp_path / "on" / "snapshot_0001.h5")
    assert a.metadata["step"] == b.metadata["step"]
    for name, values in a.gas.items():
        assert (values == b.gas[name]).all(), name


def test_a_signal_stops_a_block_run_at_the_next_substep(tmp_path):
    """A signal in the middle of a long top step (received during substep 20 of the first, found by its
    end's collective): the top step ends at the next substep and the run stops there with its checkpoint,
    not at the top step's end."""
    import signal

    from pasph.cli import load_scene
    from pasph.core import stop
    from pasph.core.simulation import Simulation
    from pasph.io.snapshot import read_snapshot
    from pasph.parallel.comm import Comm

    scene, cfg = load_scene("sedov2d", ["initial.n_side=32", "time.stepping=block", "output.snapshots=2",
                                        "output.progress=false"])
    sim = Simulation.from_scene(scene, cfg, Comm())
    close_step = sim.close_step

    def signalled(dt, entries=()):
        if sim.step == 19:
            stop._received.append(signal.SIGTERM)
        return close_step(dt, entries)

    sim.close_step = signalled
    stop._received.clear()
    try:
        with pytest.raises(stop.Interrupted) as stopped:
            sim.run(str(tmp_path))
    finally:
        stop._received.clear()
    assert sim.integrator.counts["top_steps"] == 1                 # still in the first top step
    assert read_snapshot(stopped.value.checkpoint).metadata["step"] == 21


def test_tilted_pancake_on_block_steps_keeps_its_shocks(run_scenes):
    """Gas and dark matter, PM gravity on the top step, comoving kicks: the accretion shocks sit where the
    global step puts them (within a sheet spacing), no preshock gas is heated, fewer gas updates."""
    (glob, glob_updates), (block, block_updates) = global_and_block(run_scenes, "pancake2d_tilted",
                                                                    ["initial.n_side=32"])
    spacing = 1.0 / 32
    for side in ("left", "right"):
        shift = block["diagnostics"]["shock"][side]["x_shock"] - glob["diagnostics"]["shock"][side]["x_shock"]
        assert abs(shift) < spacing, side
    assert block["diagnostics"]["shock"]["preshock_heated"] == glob["diagnostics"]["shock"]["preshock_heated"] == 0
    assert block_updates < 0.8 * glob_updates
    assert block["time_stepping"]["deepest_bin"] >= 2
    assert abs(block["conservation"]["momentum"]) < 1e-3


def test_two_rank_pancake_restart_on_block_steps_is_bit_identical(tmp_path):
    """On 2 ranks a snapshot wraps x back into the box, so the PM forces the top step after it starts from
    are computed again, as the restarted run computes them: the two continue bit for bit."""
    import numpy as np
    from cli_runs import MPIEXEC, pasph_ok

    from pasph.io.snapshot import read_snapshot

    if MPIEXEC is None:
        pytest.skip("no mpiexec")
    pasph_ok("run", "pancake2d_tilted", "--out", tmp_path / "whole", "--quiet", ranks=2, timeout=240,
             sets=["initial.n_side=16", "gravity.mesh=32", "time.stepping=block", "output.snapshots=4"])
    pasph_ok("run", tmp_path / "whole" / "snapshot_0001.h5", "--out", tmp_path / "on", "--quiet", ranks=2,
             timeout=240)
    for k in (2, 3):
        a = read_snapshot(tmp_path / "whole" / f"snapshot_{k:04d}.h5")
        b = read_snapshot(tmp_path / "on" / f"snapshot_{k:04d}.h5")
        for species in ("PartType0", "PartType1"):
            oa, ob = np.argsort(a.species[species]["ParticleIDs"]), np.argsort(b.species[species]["ParticleIDs"])
            for name, values in a.species[species].items():
                assert np.array_equal(values[oa], b.species[species][name][ob]), f"{species}/{name}, snapshot {k}"
