"""Property test of the command line: whatever a user types or writes, a clean refusal or a finished run.

Hypothesis drives ``uneven.cli.main`` in-process with mutated scenario and robot
TOML files (values of the wrong type or sign, NaN and infinities, huge numbers,
missing and unknown keys, broken syntax), random ``--set`` values and random
argument lists. Each invocation must end in one of:

- exit code 2 (3: a file-system error) with exactly one ``uneven: error:`` line on stderr, no traceback,
  and nothing written (the output path does not exist, the directory holding
  it gained nothing);
- exit code 0 (a completed run) or 1 (a run that stopped: fell or diverged,
  said on stderr), without a traceback;

and never hang: every example runs under a wall-clock alarm. The base files
carry tight size guards (``max_samples``, ``max_steps``) that the mutations do
not touch, so every run is short whatever the mutated duration or substeps.
"""

from __future__ import annotations

import contextlib
import io
import math
import os
import signal
import tomllib
from importlib import resources
from pathlib import Path

import pytest
from hypothesis import HealthCheck, Phase, event, given, settings
from hypothesis import strategies as st

from uneven.cli import main

#: per-example wall-clock bound [s]: a run here takes well under a second
ALARM = 30.0
#: the size guards of every base scenario (never mutated): at most 50 samples, 4000 steps
GUARDS = {"max_samples": 50, "max_steps": 4000}


class Hang(BaseException):
    """An invocation ran longer than :data:`ALARM` (BaseException: main does not catch it)."""


def _builtin(kind: str, name: str) -> dict:
    return tomllib.loads((resources.files(f"uneven.{kind}") / f"{name}.toml").read_text())


SCENARIOS = {name: _builtin("scenarios", name) for name in ("rotating-surface", "jointed-toe")}
ROBOTS = {name: _builtin("model.robots", name) for name in ("tamegaya-table1", "tamegaya-table2")}
SCENARIO_ROBOT = {"rotating-surface": "tamegaya-table1", "jointed-toe": "tamegaya-table2"}


# --- a small TOML writer (inline tables, so any nesting is one line per top-level key) ------------
def toml_key(key: str) -> str:
    return toml_value(str(key))


def toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        out = []
        for ch in value:
            if ch in '"\\':
                out.append("\\" + ch)
            elif ord(ch) < 0x20 or ord(ch) == 0x7F:
                out.append(f"\\u{ord(ch):04x}")
            else:
                out.append(ch)
        return '"' + "".join(out) + '"'
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{toml_key(k)} = {toml_value(v)}" for k, v in value.items()) + "}"
    raise TypeError(type(value))


def dumps(data: dict) -> str:
    return "".join(f"{toml_key(k)} = {toml_value(v)}\n" for k, v in data.items())


def test_toml_writer_round_trips():
    for doc in [*SCENARIOS.values(), *ROBOTS.values(), {"a": [1, 2.5, 'x\n"', {"b": math.inf}], "c": {}}]:
        assert tomllib.loads(dumps(doc)) == doc


# --- mutations --------------------------------------------------------------------------------
SCALARS = st.one_of(
    st.integers(min_value=-(2**63), max_value=2**63 - 1),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, -1, 1, 2, 0.5, -0.0, 1e-300, 1e308, -1e308, 1e9, 90.0, 180.0, 0.002, 3.0]),
    st.booleans(),
    st.text(max_size=10),
    st.sampled_from(
        ["rotating-surface", "jointed-toe", "inertial-coupling", "com-knee", "mujoco", "pinocchio", "real"]
        + ["ideal", "projected", "paper", "tamegaya-table1", "knee", "hip", "ankle", "/etc/passwd", "", " ", "foot"]
    ),
)
VALUES = st.one_of(
    SCALARS,
    st.lists(SCALARS, max_size=5),
    st.dictionaries(st.sampled_from(["a", "type", "kpx", "free", "name"]), SCALARS, max_size=3),
)


def paths(node, prefix=()):
    """Every key path (tuple of keys and list indices) in a parsed TOML document."""
    out = []
    items = node.items() if isinstance(node, dict) else enumerate(node) if isinstance(node, list) else ()
    for k, v in items:
        out.append((*prefix, k))
        out += paths(v, (*prefix, k))
    return out


EXTREMES = st.sampled_from([1e308, -1e308, 1e300, -1e300, 1e-300, 1e6, -1e6, 1e4, 0, -0.0, -1]) | st.floats()


def mutate(data, draw, protected=frozenset()) -> dict:
    """One random change: set a value (often a number to an extreme), delete a key or entry, add an unknown key."""
    candidates = [p for p in paths(data) if p[0] not in protected]
    op = draw(st.sampled_from(["set", "set", "number", "number", "delete", "unknown"]))
    if op == "number":
        numeric = [
            p for p in candidates if isinstance(_at(data, p), (int, float)) and not isinstance(_at(data, p), bool)
        ]
        candidates, op = (numeric, "number") if numeric else (candidates, "set")
    path = draw(st.sampled_from(candidates))
    parent = data
    for k in path[:-1]:
        parent = parent[k]
    if op == "number":
        parent[path[-1]] = draw(EXTREMES)
    elif op == "set":
        parent[path[-1]] = draw(VALUES)
    elif op == "delete":
        del parent[path[-1]]
    elif isinstance(parent, dict):
        parent[draw(st.sampled_from(["kpz", "colour", "Type", "phi_deg_", "mass2"]))] = draw(SCALARS)
    else:
        parent.append(draw(VALUES))
    return data


def _at(data, path):
    for k in path:
        data = data[k]
    return data


def corrupt(text: str, draw) -> str:
    """Break the syntax: insert a few characters at a random place."""
    at = draw(st.integers(min_value=0, max_value=len(text)))
    junk = draw(st.sampled_from(["=", "[", "]]", '"', "\n[x", "{", "\x00", "= =", "\n= 1"]) | st.text(max_size=4))
    return text[:at] + junk + text[at:]


SET_KEYS = [
    "duration",
    "control_period",
    "substeps",
    "plant",
    "robot",
    "controller.type",
    "controller.kpx",
    "controller.kdtheta",
    "controller.damper",
    "support.type",
    "initial.phi_deg",
    "initial.theta_deg",
    "initial.solve.free",
    "robot_options.torque_limits",
    "robot_options.foot_massless",
    "contact.model",
    "contact.timestep",
    "failure.max_torque",
    "failure.phi_max_deg",
    "recovery.window",
    "nosuch.key",
    "controller",
    "",
]
SET_VALUES = st.one_of(
    st.sampled_from(["1", "-1", "0", "nan", "inf", "-inf", "1e999", "1e9", "[1,2", "[0,0,170]", "{a=1}", "'x'"]),
    st.sampled_from(["true", "mujoco", "real", "com-knee", "jointed-toe", "0.004", "0.0015", "95", "", " ", "="]),
    st.text(max_size=8),
    st.builds(toml_value, SCALARS),
)


@st.composite
def invocation(draw, tmp: Path) -> list[str]:
    """Write (possibly mutated) scenario and robot files into ``tmp`` and return the argument list."""
    name = draw(st.sampled_from(sorted(SCENARIOS)))
    scenario = {**SCENARIOS[name], "duration": 0.006, **GUARDS}
    robot = {k: v for k, v in ROBOTS[SCENARIO_ROBOT[name]].items()}
    scenario = tomllib.loads(dumps(scenario))  # deep copy
    robot = tomllib.loads(dumps(robot))
    scenario["robot"] = "robot.toml"
    for _ in range(draw(st.integers(min_value=0, max_value=2))):
        target = draw(st.sampled_from(["scenario", "robot"]))
        if target == "scenario":
            mutate(scenario, draw, protected=frozenset(GUARDS))
        elif robot:
            mutate(robot, draw)
    scenario_text, robot_text = dumps(scenario), dumps(robot)
    if draw(st.integers(min_value=0, max_value=9)) == 0:
        if draw(st.booleans()):
            scenario_text = corrupt(scenario_text, draw)
        else:
            robot_text = corrupt(robot_text, draw)
    (tmp / "scenario.toml").write_text(scenario_text, encoding="utf-8")
    (tmp / "robot.toml").write_text(robot_text, encoding="utf-8")
    sets = []
    for _ in range(draw(st.integers(min_value=0, max_value=2))):
        sets += ["--set", f"{draw(st.sampled_from(SET_KEYS))}={draw(SET_VALUES)}"]
    out = str(tmp / "out" / "result")
    scenario_arg = str(tmp / "scenario.toml")
    command = draw(st.sampled_from(["run", "run", "run", "run", "export-mjcf", "validate", "sweep", "argv"]))
    if command == "run":
        plant = draw(st.sampled_from([[], [], ["--plant", "mujoco"]]))
        return ["run", scenario_arg, "--out", out, "--quiet", *plant, *sets]
    if command == "export-mjcf":
        real = draw(st.sampled_from([[], ["--real-contact"]]))
        return ["export-mjcf", scenario_arg, out + ".xml", *real, *sets]
    if command == "validate":
        return ["validate", scenario_arg, "--out", out, *draw(st.sampled_from([["--quiet"], []])), *sets]
    if command == "sweep":
        key = draw(st.sampled_from(["initial.phi_deg", "controller.kpx", "substeps", "robot_options.torque_limits[0]"]))
        rng = draw(st.sampled_from(["90:91:2", "1:2:2", "0:1:1", "1:1:1", "5:10:2", "1:2", "a:b:c", "2:1:3"]))
        return ["sweep", scenario_arg, "--param", f"{key}={rng}", "--workers", "1", "--quiet", "--out", out, *sets]
    vocabulary = ["run", "sweep", "validate", "export-mjcf", "keys", "list", scenario_arg, "--out", out, "--set"]
    vocabulary += ["--param", "--plant", "mujoco", "bogus", "--quiet", "--bogus", "--workers", "-1", "x=1", "--random"]
    tokens = draw(st.lists(st.sampled_from(vocabulary), max_size=6))
    if "sweep" in tokens and "--workers" not in tokens:
        tokens += ["--workers", "1"]
    return tokens


def call(argv: list[str]) -> tuple[int, str, str]:
    """Run ``uneven.cli.main(argv)`` in-process under an alarm; return exit code, stdout, stderr."""
    out, err = io.StringIO(), io.StringIO()

    def alarm(signum, frame):
        raise Hang(f"uneven {' '.join(argv)} ran longer than {ALARM} s")

    previous = signal.signal(signal.SIGALRM, alarm)
    signal.setitimer(signal.ITIMER_REAL, ALARM)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = main(argv)
            except SystemExit as exc:  # argparse: --help, usage errors
                code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
    return code, out.getvalue(), err.getvalue()


def listing(root: Path) -> dict[str, tuple[int, int]]:
    return {str(p.relative_to(root)): (p.stat().st_size, p.stat().st_mtime_ns) for p in sorted(root.rglob("*"))}


@pytest.mark.filterwarnings("ignore")
@settings(
    max_examples=int(os.environ.get("UNEVEN_PROPERTY_EXAMPLES", "50")),
    deadline=None,
    phases=[Phase.explicit, Phase.reuse, Phase.generate, Phase.shrink],  # no explain phase: its tracing is slow
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(data=st.data())
def test_any_input_is_refused_in_one_line_or_runs(tmp_path_factory, data):
    tmp = tmp_path_factory.mktemp("cli")
    argv = data.draw(invocation(tmp), label="argv")
    (tmp / "out").mkdir()
    (tmp / "cwd").mkdir()
    before = listing(tmp / "out")
    cwd = os.getcwd()
    os.chdir(tmp / "cwd")
    try:
        code, _, err = call(argv)
    finally:
        os.chdir(cwd)
    event(f"{argv[0] if argv else '-'}: exit {code}")
    assert "Traceback" not in err, err
    assert code in (0, 1, 2, 3), (code, err)
    lines = err.split("\n")  # not splitlines(): it also splits at \x1c-\x1e, \x85, \u2028
    errors = [line for line in lines if line.startswith("uneven: error:")]
    if code in (2, 3):
        # exactly one error line; anything else on stderr is progress ("label: k/N periods ...")
        assert len(errors) == 1, err
        assert all(line in errors or " periods " in line or " runs " in line for line in lines if line), err
        assert listing(tmp / "out") == before, "a refused invocation wrote into the output directory"
    else:
        assert not errors, err
