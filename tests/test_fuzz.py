"""Property-based fuzzing of every parser (issue 16, item 11): a few seconds per parser here;
``python benchmarks/fuzz.py --minutes N`` runs the same harnesses long (see tests/fuzz_targets.py).

The examples are derandomized, so the suite tests the same inputs every run; the long runs
explore. A seed file read unmutated must also pass (the seeds are valid files)."""
from __future__ import annotations

import pytest

hypothesis = pytest.importorskip("hypothesis", reason="the fuzz harnesses need hypothesis (the test extra)")
from hypothesis import HealthCheck, given, settings  # noqa: E402

from fuzz_targets import TARGETS, check, mutated, shared_data  # noqa: E402

#: examples per parser in the suite: a few seconds each on a loaded 2-core machine
EXAMPLES = {"bvh": 60, "usd": 40, "component": 40, "job": 40, "case": 80, "joint_map": 150}
SETTINGS = dict(deadline=None, derandomize=True, database=None,
                suppress_health_check=list(HealthCheck))


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz")


@pytest.mark.parametrize("name", list(TARGETS))
def test_seed_files_parse(name, work):
    target = TARGETS[name]
    seeds = target.seed_files(work)
    assert seeds
    if name in ("bvh", "usd") and shared_data() is not None:
        assert len(seeds) > 5, "USDEMO_DATA is set but its files were not found"
    for data in seeds:
        assert check(target, data, work) is None


@pytest.mark.parametrize("name", list(TARGETS))
def test_fuzz(name, work):
    target = TARGETS[name]
    seeds = target.seed_files(work)

    @settings(max_examples=EXAMPLES[name], **SETTINGS)
    @given(mutated(seeds))
    def one(data):
        failure = check(target, data, work)
        assert failure is None, f"{failure} (input of {len(data)} bytes: {data[:200]!r})"

    one()
