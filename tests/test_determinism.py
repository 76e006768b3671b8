"""Deterministic results: identical inputs give identical bits, in one process and across processes.

The QP controllers solve with ProxSuite, whose AVX builds give answers that
depend in the last bits on where the solver's work arrays fall in memory
(:mod:`uneven.core.proxsuite_build`). Between the runs compared here the
test allocates arrays of random sizes so that the heap layout differs, as it
does between runs of a real session.
"""

from __future__ import annotations

import hashlib
import subprocess
import sys

import numpy as np
import pytest

from uneven.core import proxsuite_build
from uneven.studies.run import run

CASES = [
    ("rotating-surface", "wbc-qp"),
    ("jointed-toe", "wbc-qp"),
    ("rotating-surface", "inertial-coupling-qp"),
    ("jointed-toe", "inertial-coupling-qp"),
]


def fingerprint(scenario: str, controller: str, duration: float) -> str:
    """SHA-256 of the run's q, v, tau and CoM arrays (their bytes)."""
    traj = run(scenario, [f"controller.type={controller}", f"duration={duration!r}"]).trajectory
    parts = (traj.q, traj.v, traj.tau, traj.tau_command, traj.com_x, traj.com_xdot)
    return hashlib.sha256(b"".join(np.ascontiguousarray(a).tobytes() for a in parts)).hexdigest()


def shuffle_heap(rng: np.random.Generator, keep: list) -> None:
    """Allocate a few arrays of random sizes and keep them, so later allocations land elsewhere."""
    keep += [np.empty(int(rng.integers(1, 64))) for _ in range(int(rng.integers(1, 20)))]


def test_the_qp_controllers_use_proxsuites_plain_build() -> None:
    import proxsuite

    assert proxsuite_build.BUILD == proxsuite_build.PLAIN == proxsuite._submodule.__name__


@pytest.mark.slow
@pytest.mark.parametrize(
    ("scenario", "controller", "eng"),
    [*[(*case, "default") for case in CASES], ("rotating-surface", "wbc-qp", "python")],
)
def test_identical_runs_in_one_process_are_equal_bit_for_bit(scenario: str, controller: str, eng: str) -> None:
    """On the scenario's default engine (the compiled one, calling the controller back, where built) and on Python."""
    rng, keep = np.random.default_rng(0), []
    runs = []
    extra = [] if eng == "default" else [f"engine={eng}"]
    for _ in range(3):
        shuffle_heap(rng, keep)
        traj = run(scenario, [f"controller.type={controller}", "duration=1.0", *extra]).trajectory
        runs.append(traj)
    for other in runs[1:]:
        for name in ("q", "v", "tau", "tau_command", "com_x", "com_xdot"):
            assert np.array_equal(getattr(runs[0], name), getattr(other, name)), name


def test_mpc_runs_in_one_process_are_equal_bit_for_bit() -> None:
    pytest.importorskip("crocoddyl")
    rng, keep = np.random.default_rng(1), []
    prints = set()
    for _ in range(2):
        shuffle_heap(rng, keep)
        prints.add(fingerprint("rotating-surface", "mpc", 0.2))
    assert len(prints) == 1


SCRIPT = """
import sys
import numpy as np
sys.path.insert(0, {tests!r})
from test_determinism import fingerprint, shuffle_heap
shuffle_heap(np.random.default_rng(int(sys.argv[1])), [])
print(fingerprint(sys.argv[2], sys.argv[3], float(sys.argv[4])))
"""


@pytest.mark.slow
@pytest.mark.parametrize(
    ("scenario", "controller", "duration"),
    [(*CASES[0], 1.0), (*CASES[3], 1.0), ("rotating-surface", "mpc", 0.2)],
)
def test_identical_runs_in_two_processes_are_equal_bit_for_bit(scenario: str, controller: str, duration: float) -> None:
    from pathlib import Path

    if controller == "mpc":
        pytest.importorskip("crocoddyl")
    script = SCRIPT.format(tests=str(Path(__file__).parent))
    prints = [
        subprocess.run(
            [sys.executable, "-c", script, str(seed), scenario, controller, str(duration)],
            capture_output=True,
            text=True,
            check=True,
            timeout=300,
        ).stdout.strip()
        for seed in (1, 2)
    ]
    assert prints[0] == prints[1] == fingerprint(scenario, controller, duration)


def test_proxsuite_imported_before_uneven_keeps_its_build_and_says_so() -> None:
    script = (
        "import proxsuite\n"
        "from proxsuite import instructionset\n"
        "from uneven.controllers import qp\n"
        "from uneven.core import proxsuite_build\n"
        "print(proxsuite_build.BUILD, instructionset.has_AVX2())\n"
    )
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True, timeout=120)
    build, has_avx2 = out.stdout.split()
    if build == proxsuite_build.PLAIN:  # a processor without AVX2: the plain build anyway
        assert has_avx2 == "False" and out.stderr == ""
    else:
        assert "ProxSuite was imported before uneven" in out.stderr and "import uneven first" in out.stderr


@pytest.mark.slow
def test_run_json_names_the_proxsuite_build(tmp_path) -> None:
    import json

    from uneven.reports.outputs import write_run

    write_run(run("rotating-surface", ["duration=0.05", "controller.type=wbc-qp"]), tmp_path / "out")
    record = json.loads((tmp_path / "out" / "run.json").read_text())
    assert record["versions"]["proxsuite_build"] == proxsuite_build.PLAIN
    assert record["versions"]["proxsuite"] != "not installed"
