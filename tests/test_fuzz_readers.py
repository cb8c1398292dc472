"""Property-based fuzzing of every reader (issue 10, "Done when": the fuzz test).

For every reader (capture format v1, one target per file of the tiny capture and one renaming
its object folder; HPS motion pickle and camera JSON; iReplica anchor and motion JSON; Aria
trajectory CSV and points CSV.gz; TUM; BVH; AMASS npz; the solver config file; and end-to-end
``import_capture`` of each kind, whose written capture is read back and checked), hypothesis
damages one file of a small valid input
(``tests/fuzz_seeds.py``: random bytes, truncations, flipped bytes, special files, and changes of
types, shapes, dtypes, nesting and values of its fields) and the reader must either return an
object that keeps its contract (finite, consistent shapes, increasing times; for a capture also
the physical ranges of ``hops_graph.limits``) or raise one ``HopsError`` subclass with a
one-line message - never another exception, never more than ``DEFAULT_TIMEOUT_S`` seconds and
never more than ``DEFAULT_MEMORY_BUDGET`` bytes (``RLIMIT_AS`` in a worker subprocess; the
pytest process itself is not limited).

Fixed seed (``derandomize=True``), a bounded number of examples, no example database, no
shrinking (a failure is reported as generated, with a one-line description of the damage; the
longer ``tools/fuzz_readers.py`` collects every distinct failure with its input).
"""
from __future__ import annotations

from datetime import timedelta

import pytest
from hypothesis import HealthCheck, Phase, Verbosity, given, settings

import fuzz_seeds as F

#: Examples per target in CI (30 targets; the whole file takes ~40 s on 2 idle cores).
EXAMPLES = 25

CI_SETTINGS = settings(
    max_examples=EXAMPLES,
    derandomize=True,
    database=None,
    deadline=timedelta(seconds=F.DEFAULT_TIMEOUT_S + 5),  # the worker's own limit is the real one
    phases=[Phase.explicit, Phase.generate],
    suppress_health_check=list(HealthCheck),
    print_blob=False,
    verbosity=Verbosity.quiet,  # the assertion names the damage; the inputs are large
)


@pytest.fixture(scope="module")
def pool():
    with F.ReaderPool(timeout_s=F.DEFAULT_TIMEOUT_S, memory_budget=F.DEFAULT_MEMORY_BUDGET) as p:
        yield p


def test_seeds_are_valid(pool):
    """The undamaged inputs read cleanly (so a finding is the damage's, not the seed's)."""
    for name, t in F.TARGETS.items():
        out = pool.run(F.Example(name, F.seed_files(t), "seed"))
        assert out.status == "ok", f"{name}: {out.describe()}"


def test_memory_limit_is_enforced(pool):
    """A 4 GiB allocation in the worker fails with MemoryError instead of filling the machine."""
    t = F.TARGETS["tum"]
    out = pool.run(F.Example("tum", F.seed_files(t), "selftest"), call="selftest-alloc")
    assert out.status == "memory", out.describe()


@pytest.mark.parametrize("name", list(F.TARGETS))
def test_reader_refuses_damage_cleanly(pool, name):
    @CI_SETTINGS
    @given(F.damaged(name))
    def check(example):
        out = pool.run(example)
        assert out.fine, f"{example.target}: {example.how}\n{out.describe()}"

    check()


@pytest.mark.parametrize("name", ["capture:meta.json", "capture:body.npz", "capture:objects/box/", "import:tum"])
def test_cli_refuses_damage_in_one_line(pool, name):
    """The same through ``hops-graph validate`` / ``hops-graph import``: exit code 0 or 2, one
    stderr line, no traceback (the summary printed by validate runs on every accepted capture)."""

    @settings(CI_SETTINGS, max_examples=10)
    @given(F.damaged(name))
    def check(example):
        out = pool.run(example, call=F.cli_call(name))
        assert out.fine, f"{example.target} (CLI): {example.how}\n{out.describe()}"

    check()
