"""Block timesteps (`time.stepping = block`) against the global step, judged by the exact solutions:
where a few particles set the step (a blast into cold gas) they give the same errors at a fraction of
the particle updates; where every particle's limit is alike (the Sod tube) the same errors too."""
import pytest


def errors_and_updates(run_scene, scene, sets, stepping):
    summary, _ = run_scene(scene, *sets, "output.snapshots=2", f"time.stepping={stepping}", name=stepping)
    updates = (summary["time_stepping"]["particle_updates"] if stepping == "block"
               else summary["n_particles"] * summary["n_steps"])
    return summary, updates


# ASPH's ideal-H correction relaxes H per step of the particle's own, so cold gas on long steps relaxes
# less per unit time than on the global step: its L1 is up to ~8% higher
@pytest.mark.parametrize("method, tolerance", [("sph", 1.05), ("asph", 1.12)])
def test_sedov_blast_on_block_steps_matches_the_global_step_at_a_third_of_the_updates(run_scene, method,
                                                                                       tolerance):
    sets = ["initial.n_side=48", f"smoothing.method={method}"]
    glob, glob_updates = errors_and_updates(run_scene, "sedov2d", sets, "global")
    block, block_updates = errors_and_updates(run_scene, "sedov2d", sets, "block")
    for field in ("rho", "v", "P"):           # L1 against the Sedov-Taylor solution
        assert block["errors"][field] <= tolerance * glob["errors"][field], field
    assert block_updates < glob_updates / 3
    stepping = block["time_stepping"]
    assert stepping["woken"] > 0 and stepping["deepest_bin"] >= 6 and stepping["below_own_limit"] == 0
    assert abs(block["conservation"]["energy"]) < 5e-3
    assert block["particle_updates_per_s"] == pytest.approx(block_updates / block["wall_s"])


@pytest.mark.parametrize("method", ["sph", "asph"])
def test_sod_tube_on_block_steps_keeps_the_global_step_error(run_scene, method):
    sets = [f"smoothing.method={method}"]
    glob, _ = errors_and_updates(run_scene, "sod1d", sets, "global")
    block, _ = errors_and_updates(run_scene, "sod1d", sets, "block")
    for field in ("rho", "v", "P"):
        assert block["errors"][field] <= 1.02 * glob["errors"][field], field
    assert abs(block["conservation"]["momentum"]) < 1e-6
