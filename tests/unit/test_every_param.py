"""The generated every-parameter test (issue 26), in its fast form: a sample of the cases of
`tests/every_param.py`, a different one each day; `make bench-extremes` runs them all."""
import pytest

from every_param import case_id, check, chosen, run_case

SAMPLE = chosen(120)


@pytest.mark.parametrize("case", SAMPLE, ids=[case_id(c) for c in SAMPLE])
def test_every_param_at_its_extremes(case, tmp_path, capsys):
    code, err, seconds = run_case(case, tmp_path / "run", capsys)
    check(case, code, err, seconds)


def test_every_numeric_param_is_bounded():
    """Every number a built-in schema takes has finite bounds (so a derived quantity cannot overflow)."""
    from pasph.core.config import build_schema
    from pasph.scenes import SCENES
    limit = {int: 2 ** 63, float: 1e20}
    unbounded = [f"{name}:{section}.{key}" for name in SCENES for section, entries in
                 build_schema(SCENES[name]()).items() for key, p in entries.items()
                 if p.kind in limit and (p.bounds is None or not all(abs(b) <= limit[p.kind] for b in p.bounds[:2]))]
    assert not unbounded, unbounded
