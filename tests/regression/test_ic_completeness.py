"""An initial-conditions file is read completely or refused (issue 26, item 2): another particle type,
dark matter without its masses, an incomplete cosmology, a later start without one, a dataset or attribute the reader does not use, counts that disagree with the rows,
non-zero components beyond the dimension, a missing Dimension that the coordinates do not give, entropies
and multi-file sets each end with one line and exit 2 (on 1 rank in process, on 2 under mpiexec), and
`--set initial.file` cannot swap the file `pasph run FILE` names.  A GADGET file with its masses in
MassTable only is read."""
import h5py
import numpy as np
import pytest
from cli_runs import needs_mpiexec, pasph, refused

from pasph.cli import main

N = 64


def write_ic(path, dimension=1, extra=None):
    """A periodic 1D tube of N equal-mass particles, as SWIFT / swiftsimio lay it out (N x 3 padded)."""
    x = (np.arange(N) + 0.5) / N
    with h5py.File(path, "w") as fh:
        header = fh.create_group("Header")
        header.attrs["BoxSize"] = np.array([1.0])
        header.attrs["Dimension"] = np.array([dimension])
        header.attrs["NumPart_ThisFile"] = np.array([N, 0, 0, 0, 0, 0, 0])
        header.attrs["NumPart_Total"] = np.array([N, 0, 0, 0, 0, 0, 0])
        header.attrs["NumPart_Total_HighWord"] = np.zeros(7, dtype=np.int64)
        header.attrs["MassTable"] = np.array([1.0 / N, 0, 0, 0, 0, 0, 0])
        header.attrs["Scale-factor"] = np.array([1.0])
        gas = fh.create_group("PartType0")
        gas["Coordinates"] = np.c_[x, np.zeros((N, 2))]
        gas["Velocities"] = np.zeros((N, 3))
        gas["Masses"] = np.full(N, 1.0 / N)
        gas["InternalEnergy"] = np.ones(N)
        gas["SmoothingLengths"] = np.full(N, 1.2348 / N)
        gas["ParticleIDs"] = np.arange(N, dtype=np.uint64) + 1
        if extra is not None:
            extra(fh)


def run_file(path, tmp_path, capsys, *sets, out="out"):
    args = ["run", str(path), "--out", str(tmp_path / out), "--quiet", "--set", "time.t_end=0.001"]
    for s in sets:
        args += ["--set", s]
    code = main(args)
    return code, capsys.readouterr().err.strip().splitlines()


def dark_matter(fh):
    dm = fh.create_group("PartType1")
    dm["Coordinates"] = np.zeros((8, 3))
    fh["Header"].attrs["NumPart_Total"] = np.array([N, 8, 0, 0, 0, 0, 0])
    fh["Header"].attrs["NumPart_ThisFile"] = np.array([N, 8, 0, 0, 0, 0, 0])


def dark_matter_potential(fh):
    dark_matter(fh)
    fh["PartType1/Velocities"] = np.zeros((8, 3))
    fh["PartType1/Potential"] = np.zeros(8)


def stars(fh):
    fh.create_group("PartType4")["Coordinates"] = np.zeros((3, 3))


def gadget_cosmology(fh):
    fh["Header"].attrs["Redshift"] = np.array([49.0])


def omega(fh):
    fh["Header"].attrs["Omega0"] = np.array([0.3])


def cosmology_group(fh):
    fh.create_group("Cosmology").attrs["Omega_m"] = 0.3


def unknown_dataset(fh):
    fh["PartType0/Densities"] = np.ones(N)


def unknown_attribute(fh):
    fh["Header"].attrs["Flag_Sfr"] = np.array([1])


def miscount(fh):
    fh["Header"].attrs["NumPart_Total"] = np.array([N + 1, 0, 0, 0, 0, 0, 0])


def z_column(fh):
    del fh["PartType0/Coordinates"]
    x = (np.arange(N) + 0.5) / N
    fh["PartType0/Coordinates"] = np.c_[x, np.zeros(N), np.full(N, 0.25)]


def no_dimension(fh):
    del fh["Header"].attrs["Dimension"]


def entropy(fh):
    fh["Header"].attrs["Flag_Entropy_ICs"] = np.array([1])


def several_files(fh):
    fh["Header"].attrs["NumFilesPerSnapshot"] = np.array([2])


def later_start(fh):
    fh["Header"].attrs["Time"] = np.array([0.5])


CASES = {
    "dark matter without masses": (dark_matter, ["PartType1/Masses is missing"]),
    "dark matter's unused dataset": (dark_matter_potential, ["PartType1/Potential"]),
    "stars": (stars, ["PartType4", "3 particles"]),
    "gadget redshift": (gadget_cosmology, ["Header/Redshift = 49", "states no cosmology"]),
    "gadget omega": (omega, ["Header/OmegaLambda is missing", "incomplete"]),
    "cosmology group": (cosmology_group, ["Cosmology/Omega_lambda is missing", "incomplete"]),
    "unused dataset": (unknown_dataset, ["PartType0/Densities"]),
    "unused attribute": (unknown_attribute, ["Header/Flag_Sfr"]),
    "counts": (miscount, ["NumPart_Total[0] = 65", "64 rows"]),
    "z beyond the dimension": (z_column, ["PartType0/Coordinates", "beyond", "Dimension = 1"]),
    "no dimension": (no_dimension, ["Header/Dimension is missing"]),
    "entropies": (entropy, ["Flag_Entropy_ICs"]),
    "several files": (several_files, ["NumFilesPerSnapshot"]),
    "a later start": (later_start, ["Header/Time = 0.5"]),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_what_the_reader_would_not_use_is_refused(tmp_path, capsys, case):
    change, words = CASES[case]
    path = tmp_path / "ics.hdf5"
    write_ic(path, extra=change)
    code, lines = run_file(path, tmp_path, capsys)
    assert code == 2 and len(lines) == 1 and lines[0].startswith("pasph: error: initial.file:"), lines
    assert str(path) in lines[0] and all(w in lines[0] for w in words), lines[0]
    assert not (tmp_path / "out").exists()


def test_the_complete_file_runs_and_a_gadget_mass_table_is_read(tmp_path, capsys):
    path = tmp_path / "ics.hdf5"
    write_ic(path)
    assert run_file(path, tmp_path, capsys)[0] == 0
    gadget = tmp_path / "gadget.hdf5"
    write_ic(gadget, extra=lambda fh: fh["PartType0"].pop("Masses"))
    code, lines = run_file(gadget, tmp_path, capsys, "output.snapshots=2", out="gadget")
    assert code == 0, lines
    with h5py.File(tmp_path / "gadget" / "snapshot_0000.h5") as fh:
        assert np.all(fh["PartType0/Masses"][:] == 1.0 / N)


def test_set_cannot_swap_the_file_run_names(tmp_path, capsys):
    path, other = tmp_path / "a.hdf5", tmp_path / "b.hdf5"
    write_ic(path)
    write_ic(other)
    code, lines = run_file(path, tmp_path, capsys, f"initial.file='{other}'")
    assert code == 2 and len(lines) == 1 and "initial.file" in lines[0] and "give the file once" in lines[0]


@needs_mpiexec
@pytest.mark.parametrize("case", ["dark matter without masses", "z beyond the dimension"])
def test_refused_on_two_ranks_with_one_line(tmp_path, case):
    change, words = CASES[case]
    path = tmp_path / "ics.hdf5"
    write_ic(path, extra=change)
    done = pasph("run", path, "--out", tmp_path / "out", "--quiet", ranks=2, sets=["time.t_end=0.001"])
    refused(done, "initial.file", *words)
