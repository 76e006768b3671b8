"""scripts/test.sh is safe on a shared machine: free ports, private temporary directory, stops only its own Ray."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

SCRIPT = (Path(__file__).resolve().parents[1] / "scripts" / "test.sh").read_text()
CODE = "\n".join(line for line in SCRIPT.splitlines() if not line.lstrip().startswith("#"))


def test_script_is_valid_bash() -> None:
    subprocess.run(["bash", "-n", "-c", SCRIPT], check=True)


def test_no_fixed_port_and_every_ray_port_is_picked_free() -> None:
    assert not re.search(r"port[= ]+\d", CODE), "a fixed port collides with other users' clusters"
    assert 's.bind(("127.0.0.1", 0))' in CODE
    from uneven.studies.sweep.backends.ray_backend import PORT_OPTIONS  # every port a Ray head listens on

    for option in PORT_OPTIONS:
        assert re.search(rf'{option}="\$\w+"', CODE), option


def test_logs_and_ray_temp_dir_are_private_and_removed() -> None:
    assert 'work=$(mktemp -d "${TMPDIR:-/tmp}/uneven-test.XXXXXX")' in CODE
    assert '--temp-dir="$work/ray"' in CODE
    assert '>"$work/ray-start.log"' in CODE
    assert not re.search(r"/tmp/[\w.-]+\.log", CODE), "a fixed log path is shared by every user"
    assert 'rm -rf "$work"' in CODE and "trap cleanup EXIT" in CODE


def test_stops_only_the_cluster_it_started() -> None:
    assert "ray stop" not in CODE, "`ray stop` stops every Ray cluster on the machine"
    assert "setsid python -m ray.scripts.scripts start --head --block" in CODE
    assert 'kill -TERM -- "-$ray_pid"' in CODE
    assert "pkill" not in CODE and "killall" not in CODE


def test_runs_the_suite_on_a_few_xdist_workers_with_the_groups_kept_together() -> None:
    assert 'python -m pytest -n "$workers" --dist loadgroup "$@"' in CODE  # the caller's arguments come last
    assert "workers=${UNEVEN_TEST_WORKERS:-2}" in CODE  # not -n auto: one worker per core on a shared machine
