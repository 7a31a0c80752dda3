"""Cosmological initial-condition files run as given (issue 25, item 1): a GADGET-style Lambda-CDM IC of gas
and dark matter (Header cosmology, h-factors, velocities / sqrt(a)) runs with `pasph run ics.hdf5 --set
cosmology.a_end=1`, its cosmology taken from the header, and the single long-wavelength mode it carries
grows in each species as linear theory's D(a) / D(a_start) within 1%; the same particles in SWIFT's
convention (Cosmology and Units groups, no h-factors) give the same run; 2 ranks agree with 1; a restart
needs only its snapshot; other particle types and headers that contradict the run end with one line."""
import math

import h5py
import numpy as np
import pytest
from cli_runs import needs_mpiexec, pasph_ok
from cosmo_ics import BOX_MPC_H, HUBBLE_H, OMEGA_M, background, mode_amplitude, write_lcdm_ic

from pasph.cli import main

N = 16
SETS = ["cosmology.a_end=1", "gravity.mesh=64", "cosmology.max_dlna=0.03"]
BOX_KPC = BOX_MPC_H * 1e3 / HUBBLE_H


def run(path, out, capsys, *sets):
    args = ["run", str(path), "--out", str(out), "--quiet"]
    for s in list(sets) or SETS:
        args += ["--set", s]
    code = main(args)
    return code, capsys.readouterr().err.strip().splitlines()


def snapshot(path):
    """(a, {type: (positions, velocities)} in id order) of a snapshot."""
    with h5py.File(path) as fh:
        a = float(np.ravel(fh["Header"].attrs["Scale-factor"])[0])
        out = {}
        for group in ("PartType0", "PartType1"):
            order = np.argsort(fh[f"{group}/ParticleIDs"][:])
            out[group] = fh[f"{group}/Coordinates"][:][order], fh[f"{group}/Velocities"][:][order]
    return a, out


def growth_errors(out, sites):
    """Per snapshot: (a, each species' mode amplitude over linear theory's, minus 1)."""
    cosmo = background()
    rows = []
    first = None
    for path in sorted(out.glob("snapshot_????.h5")):
        a, species = snapshot(path)
        amps = [mode_amplitude(species[g][0], s, BOX_KPC) for g, s in zip(("PartType0", "PartType1"), sites)]
        first = first or (a, amps)
        ratio = cosmo.growth(a) / cosmo.growth(first[0])
        rows.append((a, [amp / amp0 / ratio - 1.0 for amp, amp0 in zip(amps, first[1])]))
    return rows


@pytest.fixture(scope="module")
def gadget_run(tmp_path_factory):
    """The GADGET-style file and its run on 1 rank (in process)."""
    tmp = tmp_path_factory.mktemp("gadget")
    sites = write_lcdm_ic(tmp / "ics.hdf5", n=N)
    assert main(["run", str(tmp / "ics.hdf5"), "--out", str(tmp / "out"), "--quiet"]
                + sum((["--set", s] for s in SETS), [])) == 0
    return tmp, sites


def test_each_species_mode_grows_as_linear_lambda_cdm(gadget_run):
    tmp, sites = gadget_run
    rows = growth_errors(tmp / "out", sites)
    assert len(rows) == 5 and abs(rows[-1][0] - 1.0) < 1e-12
    for a, errors in rows:
        assert all(abs(e) < 0.01 for e in errors), (a, errors)
    import json
    summary = json.loads((tmp / "out" / "summary.json").read_text())
    cosmology = summary["parameters"]["cosmology"]
    assert cosmology["Omega_m"] == OMEGA_M and abs(cosmology["a_start"] - 0.02) < 1e-15
    assert math.isclose(cosmology["H0"], 0.1 * HUBBLE_H, rel_tol=1e-12)        # kpc / (km/s) time units
    with h5py.File(tmp / "out" / "snapshot_0000.h5") as fh:     # the h-factors undone: kpc, 1e10 Msun
        assert math.isclose(float(np.ravel(fh["Header"].attrs["BoxSize"])[0]), BOX_KPC, rel_tol=1e-12)


def test_swift_convention_gives_the_same_run(gadget_run, tmp_path, capsys):
    tmp, _ = gadget_run
    write_lcdm_ic(tmp_path / "swift.hdf5", n=N, style="swift")
    # to the first output after the start (a = 0.265): the same steps as the GADGET run's up to there
    code, lines = run(tmp_path / "swift.hdf5", tmp_path / "out", capsys, *SETS, "cosmology.a_end=0.265",
                      "output.snapshots=2")
    assert code == 0, lines
    _, theirs = snapshot(tmp_path / "out" / "snapshot_0001.h5")
    _, ours = snapshot(tmp / "out" / "snapshot_0001.h5")
    for group in ours:
        # the h and sqrt(a) conversions round differently: 1e-16 at the start, amplified by the gas's dynamics
        assert np.abs(theirs[group][0] - ours[group][0]).max() < 1e-6 * BOX_KPC
        assert np.abs(theirs[group][1] - ours[group][1]).max() < 1e-5 * np.abs(ours[group][1]).max()


def test_restart_needs_only_the_snapshot(gadget_run, tmp_path, capsys):
    tmp, _ = gadget_run
    (tmp / "ics.hdf5").rename(tmp / "ics.moved")           # the run's IC file is gone
    try:
        code, lines = run(tmp / "out" / "snapshot_0003.h5", tmp_path / "again", capsys, "output.progress=false")
    finally:
        (tmp / "ics.moved").rename(tmp / "ics.hdf5")
    assert code == 0, lines
    _, restarted = snapshot(tmp_path / "again" / "snapshot_0004.h5")
    _, straight = snapshot(tmp / "out" / "snapshot_0004.h5")
    for group in straight:
        assert np.array_equal(restarted[group][0], straight[group][0])


@needs_mpiexec
def test_two_ranks_agree_with_one(gadget_run, tmp_path):
    tmp, sites = gadget_run
    pasph_ok("run", tmp / "ics.hdf5", "--out", tmp_path / "out", "--quiet", ranks=2, sets=SETS, timeout=240)
    for a, errors in growth_errors(tmp_path / "out", sites):
        assert all(abs(e) < 0.01 for e in errors), (a, errors)
    _, two = snapshot(tmp_path / "out" / "snapshot_0004.h5")
    _, one = snapshot(tmp / "out" / "snapshot_0004.h5")
    for group in one:
        assert np.abs(two[group][0] - one[group][0]).max() < 1e-10 * BOX_KPC


def set_attr(where, name, value):
    def change(fh):
        fh[where].attrs[name] = value
    return change


def drop_attr(where, name):
    def change(fh):
        del fh[where].attrs[name]
    return change


def add_stars(fh):
    fh.create_group("PartType4")["Coordinates"] = np.zeros((3, 3))


def dark_matter_only(fh):
    del fh["PartType0"]
    count = np.array([0, len(fh["PartType1/Coordinates"]), 0, 0, 0, 0], dtype=np.uint32)
    fh["Header"].attrs["NumPart_Total"] = count
    fh["Header"].attrs["NumPart_ThisFile"] = count


def lower_matter_density(fh):
    fh["Header"].attrs["Omega0"] = 0.25
    fh["Header"].attrs["OmegaLambda"] = 0.75


def both_styles(fh):
    fh.create_group("Cosmology").attrs["Omega_m"] = OMEGA_M


REFUSED = {
    "stars": ("gadget", add_stars, (), ["PartType4 holds 3 particles"]),
    "dark matter only": ("gadget", dark_matter_only, (), ["dark matter only"]),
    "baryon fraction": ("gadget", set_attr("Header", "OmegaBaryon", 0.1), (), ["gas is 0.1667 of the mass",
                                                                             "Omega_b / Omega_m = 0.3333"]),
    "matter density": ("gadget", lower_matter_density, (), ["mean density is 1.2 x Omega_m rho_crit"]),
    "not flat": ("gadget", set_attr("Header", "OmegaLambda", 0.6), (), ["Omega_m + Omega_Lambda = 0.9", "flat"]),
    "redshift": ("gadget", set_attr("Header", "Redshift", 20.0), (), ["Header/Redshift gives a = 0.04761905",
                                                                      "Header/Time gives a = 0.02"]),
    "incomplete": ("gadget", drop_attr("Header", "HubbleParam"), (), ["Header/HubbleParam is missing"]),
    "twice": ("gadget", both_styles, (), ["cosmology twice"]),
    "radiation": ("swift", set_attr("Cosmology", "Omega_r", 1e-4), (), ["Cosmology/Omega_r = 0.0001"]),
    "unknown cosmology": ("swift", set_attr("Cosmology", "Omega_fld", 0.1), (), ["Cosmology/Omega_fld"]),
    "another start": ("gadget", None, ("cosmology.a_start=0.05",), ["cosmology.a_start", "a = 0.02"]),
    "another Omega_m": ("gadget", None, ("cosmology.Omega_m=0.25", "cosmology.Omega_Lambda=0.75"),
                        ["cosmology.Omega_m", "1.2 x Omega_m rho_crit"]),
    "h-factors kept": ("gadget", None, ("initial.cleanup_h_factors=false",), ["mean density is 2.041",
                                                                             "cleanup_h_factors"]),
    "reflecting walls": ("gadget", None, ("initial.boundaries='reflecting'",), ["initial.boundaries", "periodic"]),
}


@pytest.mark.parametrize("case", sorted(REFUSED))
def test_what_contradicts_the_run_is_refused(tmp_path, capsys, case):
    style, change, sets, words = REFUSED[case]
    path = tmp_path / "ics.hdf5"
    write_lcdm_ic(path, n=4, style=style, extra=change)
    code, lines = run(path, tmp_path / "out", capsys, "cosmology.a_end=1", *sets)
    assert code == 2 and len(lines) == 1 and lines[0].startswith("pasph: error:"), lines
    assert all(w in lines[0] for w in words), lines[0]
    assert not (tmp_path / "out").exists()
