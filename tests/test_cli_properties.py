"""Property test of the command line: whatever a user types or writes, a clean refusal or a finished run.

Hypothesis drives ``uneven.cli.main`` in-process with mutated scenario and robot
TOML files (values of the wrong type or sign, NaN and infinities, huge numbers,
integers beyond float range, missing and unknown keys, broken syntax, nesting
thousands deep), hostile strings in every name field and override (newlines,
quotes, ``<!--``, ``</script>``, ``$``, control characters, very long), random
``--set`` values, random argument lists, non-regular files (FIFO, device,
symbolic link to a device, directory, /proc) for every file key and for
``--out``, and damaged outputs for ``animate`` and ``sweep --resume``. Each
invocation must end in one of:

- exit code 2 (3: a file-system error) with exactly one ``uneven: error:`` line on stderr, no traceback,
  and nothing written (the output path does not exist, the directory holding
  it gained nothing);
- exit code 0 (a completed run) or 1 (a run that stopped: fell or diverged,
  said on stderr), without a traceback;

and never hang (every example runs under a CPU-time and a wall-clock alarm), never write
outside ``--out`` (the rest of the example's directory and the working
directory are unchanged). The base files
carry tight size guards (``max_samples``, ``max_steps``) that the mutations do
not touch, so every run is short whatever the mutated duration or substeps.
"""

from __future__ import annotations

import contextlib
import io
import json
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
#: per-example wall-clock bound [s], for an invocation that blocks (a FIFO opened for reading, say) without
#: using the CPU; on a machine shared by several test runs the wall clock runs several times the CPU's
WALL = 180.0
#: the size guards of every base scenario (never mutated): at most 50 samples, 4000 steps
GUARDS = {"max_samples": 50, "max_steps": 4000}


class Hang(BaseException):
    """An invocation used more than :data:`ALARM` s of CPU or :data:`WALL` s of wall clock (main does not catch it)."""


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
            elif 0xD800 <= ord(ch) <= 0xDFFF:  # not Unicode text: a file holds U+FFFD instead
                out.append("\\ufffd")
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
#: hostile strings for every name field and override
HOSTILE = st.sampled_from(
    [
        "zz\nmassless = true #",
        "evil\nname",
        "x<!--<script>",
        "</script><script>alert(1)</script>",
        "$\\frac{$",
        "$x$",
        'q"uo\\te',
        "ctrl\x01\x1b[31m\x7f",
        "a\u2028b\u2029c",
        "__UNEVEN_TITLE__/*__UNEVEN_DATA__*/null",
        "L" * 20000,
        "\ud800",
    ]
)
#: integers beyond float range (and beyond 64 bits)
HUGE_INTS = st.sampled_from([10**400, -(10**400), 2**64, -(2**63) - 1, 10**4000])
SCALARS = st.one_of(
    st.integers(min_value=-(2**63), max_value=2**63 - 1),
    HUGE_INTS,
    HOSTILE,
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


EXTREMES = (
    st.sampled_from([1e308, -1e308, 1e300, -1e300, 1e-300, 1e6, -1e6, 1e4, 0, -0.0, -1]) | st.floats() | HUGE_INTS
)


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


#: name fields of the scenario and the robot (the hostile strings go there too)
NAME_FIELDS = [
    ("scenario", ("name",)),
    ("scenario", ("description",)),
    ("robot", ("name",)),
    ("robot", ("description",)),
]
NAME_FIELDS += [("robot", ("links", 0, "name")), ("robot", ("joints", 0, "name")), ("robot", ("source",))]


def deep(draw) -> str:
    """A TOML line nested far deeper than allowed: arrays, inline tables, a table header or a dotted key."""
    n = draw(st.sampled_from([33, 100, 3000]))
    kind = draw(st.sampled_from(["array", "table", "header", "dotted"]))
    if kind == "array":
        return "deep = " + "[" * n + "]" * n
    if kind == "table":
        return "deep = " + "{a = " * n + "1" + "}" * n
    if kind == "header":
        return "[" + ".".join(["a"] * n) + "]\nb = 1"
    return ".".join(["a"] * n) + " = 1"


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
    "name",
    "description",
    "controller.natural_frequency",
    "controller.damping_ratio",
    "disturbance[0].seed",
    "nosuch.key",
    "controller",
    "",
]
SET_VALUES = st.one_of(
    HOSTILE,
    st.builds(str, HUGE_INTS),
    st.just("9" * 5000),  # more digits than Python converts
    st.sampled_from(["[" * 3000 + "]" * 3000, "{a=" * 50 + "1" + "}" * 50, "[1e400]", "[0, " + "9" * 400 + ", 0]"]),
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
    for _ in range(draw(st.integers(min_value=0, max_value=1))):  # a hostile string in a name field
        target, path = draw(st.sampled_from(NAME_FIELDS))
        node = scenario if target == "scenario" else robot
        with contextlib.suppress(KeyError, IndexError, TypeError):
            parent = _at(node, path[:-1])
            if isinstance(parent, (dict, list)):
                parent[path[-1]] = draw(HOSTILE).replace("\ud800", "\ufffd")  # TOML files hold Unicode text
    scenario_text, robot_text = dumps(scenario), dumps(robot)
    if draw(st.integers(min_value=0, max_value=14)) == 0:  # nesting far beyond the bound
        line = deep(draw)
        if draw(st.booleans()):
            scenario_text = line + "\n" + scenario_text if not line.startswith("[") else scenario_text + line + "\n"
        else:
            robot_text = line + "\n" + robot_text if not line.startswith("[") else robot_text + line + "\n"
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
    command = draw(st.sampled_from(["run", "run", "run", "run", "export-mjcf", "validate", "sweep", "argv"] + EXTRA))
    if command == "special":
        return special_invocation(draw, tmp, sets)
    if command == "animate-damaged":
        return ["animate", str(damaged_run(draw, tmp)), "--fps", "5", "--out", str(tmp / "out" / "a.gif")]
    if command == "resume-damaged":
        return [*SWEEP_BASE, "--out", str(damaged_sweep(draw, tmp)), "--resume", "--quiet"]
    if command == "import-urdf":
        name = draw(HOSTILE | st.text(max_size=8))
        urdf = tmp / "toy.urdf"
        urdf.write_text(TOY_URDF.replace('"foot"', f'"{draw(URDF_NAMES)}"'))
        return [
            "import-urdf",
            str(urdf),
            "--contact",
            "sole",
            "--joints",
            "ankle,knee,hip",
            "--name",
            name,
            "--out",
            out + ".toml",
        ]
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


# --- non-regular files, damaged outputs ------------------------------------------------------------
EXTRA = ["special", "special", "animate-damaged", "resume-damaged", "import-urdf"]
#: URDF names with entities: a newline, a quote, a control character
URDF_NAMES = st.sampled_from(["zz&#10;massless = true #", "&#10;mass = 999.0", "q&quot;&apos;", "a&#x1;b", "foot"])
TOY_URDF = """<?xml version="1.0"?>
<robot name="toy">
  <link name="foot"><inertial><mass value="1.0"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.01"/>
  </inertial></link>
  <link name="sole"/>
  <joint name="sole_fixed" type="fixed"><parent link="foot"/><child link="sole"/><origin xyz="0 0 -0.05"/></joint>
  <link name="shin"><inertial><origin xyz="0 0 0.2"/><mass value="3.0"/>
    <inertia ixx="0.05" ixy="0" ixz="0" iyy="0.06" iyz="0" izz="0.01"/></inertial></link>
  <joint name="ankle" type="revolute"><parent link="foot"/><child link="shin"/><origin xyz="0 0 0.05"/>
    <axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="50" velocity="1"/></joint>
  <link name="thigh"><inertial><origin xyz="0 0 0.15"/><mass value="5.0"/>
    <inertia ixx="0.08" ixy="0" ixz="0" iyy="0.09" iyz="0" izz="0.02"/></inertial></link>
  <joint name="knee" type="revolute"><parent link="shin"/><child link="thigh"/><origin xyz="0 0 0.4"/>
    <axis xyz="0 1 0"/><limit lower="0" upper="2" effort="80" velocity="1"/></joint>
  <link name="torso"><inertial><origin xyz="0 0 0.3"/><mass value="20.0"/>
    <inertia ixx="0.8" ixy="0" ixz="0" iyy="0.7" iyz="0" izz="0.3"/></inertial></link>
  <joint name="hip" type="revolute"><parent link="thigh"/><child link="torso"/><origin xyz="0 0 0.4"/>
    <axis xyz="0 1 0"/><limit lower="-2" upper="1" effort="120" velocity="1"/></joint>
</robot>
"""


def special(draw, tmp: Path) -> Path:
    """A path that is no regular file: a FIFO, a device, a link to a device, a directory, a /proc file."""
    kind = draw(st.sampled_from(["fifo", "device", "link", "directory", "proc"]))
    path = tmp / f"special-{kind}.toml"
    if kind == "fifo":
        os.mkfifo(path)
    elif kind == "device":
        return Path("/dev/zero")
    elif kind == "link":
        path.symlink_to("/dev/zero")
    elif kind == "directory":
        path.mkdir()
    else:
        return Path("/proc/self/environ")
    return path


def special_invocation(draw, tmp: Path, sets: list[str]) -> list[str]:
    """A non-regular file for one file key (scenario, robot, URDF, CSV, run and sweep dirs) or for the output."""
    path = str(special(draw, tmp))
    out = str(tmp / "out" / "result")
    scenario_arg = str(tmp / "scenario.toml")
    where = draw(st.sampled_from(["scenario", "robot", "urdf", "csv", "out", "animate-out", "mjcf-out", "urdf-out"]))
    if where == "scenario":
        return ["run", path, "--out", out, "--quiet", *sets]
    if where == "robot":
        return ["run", scenario_arg, "--set", f"robot={path}", "--out", out, "--quiet"]
    if where == "urdf":
        if draw(st.booleans()):
            return ["import-urdf", path, "--contact", "a", "--joints", "j", "--name", "n", "--out", out + ".toml"]
        table = f'{{urdf = "{path}", contact = "a", joints = ["j"]}}'
        return ["run", scenario_arg, "--set", f"robot={table}", "--out", out, "--quiet"]
    if where == "csv":
        motion = ["--set", "disturbance[0].type=support-motion", "--set", "disturbance[0].coordinate=tilt"]
        return [
            "run",
            scenario_arg,
            *motion,
            "--set",
            "disturbance[0].shape=csv",
            "--set",
            f"disturbance[0].file={path}",
            "--out",
            out,
            "--quiet",
        ]
    if where == "animate-out":
        return ["animate", str(damaged_run(draw, tmp, intact=True)), "--out", path, "--overwrite", "--fps", "5"]
    if where == "mjcf-out":
        return ["export-mjcf", scenario_arg, path, "--overwrite"]
    if where == "urdf-out":
        return ["import-urdf", "x.urdf", "--contact", "a", "--joints", "j", "--name", "n", "--out", path, "--overwrite"]
    command = draw(st.sampled_from(["run", "validate", "sweep"]))
    if command == "sweep":
        return ["sweep", scenario_arg, "--param", "initial.phi_deg=90:91:2", "--workers", "1", "--quiet", "--out", path]
    return [command, scenario_arg, "--out", path, "--quiet"]


_OUTPUTS: dict[str, Path] = {}
SWEEP_BASE = [
    "sweep",
    "rotating-surface",
    "--param",
    "initial.phi_deg=90:91:2",
    "--set",
    "duration=0.02",
    "--workers",
    "1",
]


def _made(kind: str) -> Path:
    """A run directory and a sweep directory, made once per session (copied and damaged per example)."""
    import tempfile

    if kind not in _OUTPUTS:
        root = Path(tempfile.mkdtemp(prefix="uneven-property-"))
        if kind == "run":
            argv = ["run", "rotating-surface", "--set", "duration=0.02", "--out", str(root / "run"), "--quiet"]
        else:
            argv = [*SWEEP_BASE, "--out", str(root / "sweep"), "--quiet"]
        assert call(argv)[0] == 0
        _OUTPUTS[kind] = root / kind
    return _OUTPUTS[kind]


def _damage(draw, path: Path) -> None:
    """One random damage to a file: truncated, a span replaced, a JSON key removed or retyped, emptied."""
    data = path.read_bytes()
    how = draw(st.sampled_from(["truncate", "splice", "json", "json", "empty", "garble-line"]))
    if how == "truncate":
        data = data[: draw(st.integers(min_value=0, max_value=max(0, len(data) - 1)))]
    elif how == "splice":
        at = draw(st.integers(min_value=0, max_value=len(data)))
        junk = draw(st.sampled_from([b"\x00", b"{", b"]", b'"', b"\n", b",,", b"nan", b"\xff\xfe", b"1e999"]))
        data = data[:at] + junk + data[at + draw(st.integers(min_value=0, max_value=8)) :]
    elif how == "json" and path.suffix == ".json":
        with contextlib.suppress(ValueError):
            record = json.loads(data)
            paths_ = [p for p in paths(record) if len(p) <= 4]
            if paths_:
                p = draw(st.sampled_from(paths_))
                parent = _at(record, p[:-1])
                if draw(st.booleans()):
                    del parent[p[-1]]
                else:
                    parent[p[-1]] = draw(st.sampled_from(["x", -1, None, [], {}, 1e308, True, 10**30]))
            data = json.dumps(record).encode()
    elif how == "empty":
        data = b""
    else:
        lines = data.split(b"\n")
        k = draw(st.integers(min_value=0, max_value=max(0, len(lines) - 1)))
        lines[k] = draw(st.sampled_from([b"garbage", b"{", b'{"run_index": 99}', b"1,2,3", b"t,x_g"]))
        data = b"\n".join(lines)
    path.write_bytes(data)


def damaged_run(draw, tmp: Path, intact: bool = False) -> Path:
    import shutil

    d = tmp / "run-copy"
    shutil.copytree(_made("run"), d)
    if not intact:
        _damage(draw, d / draw(st.sampled_from(["run.json", "timeseries.csv"])))
    return d


def damaged_sweep(draw, tmp: Path) -> Path:
    """A copy of the finished sweep inside --out's directory, as if interrupted, with one file damaged."""
    import shutil

    import pyarrow.parquet as pq

    d = tmp / "out" / "sweep"
    shutil.copytree(_made("sweep"), d)
    rows = pq.read_table(d / "results.parquet").to_pylist()
    (d / "rows.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows[: draw(st.integers(0, len(rows)))]))
    info = json.loads((d / "sweep.json").read_text())
    info["state"] = "interrupted"
    (d / "sweep.json").write_text(json.dumps(info))
    _damage(draw, d / draw(st.sampled_from(["sweep.json", "results.parquet", "rows.jsonl", "rows.jsonl"])))
    return d


def call(argv: list[str]) -> tuple[int, str, str]:
    """Run ``uneven.cli.main(argv)`` in-process under an alarm; return exit code, stdout, stderr."""
    out, err = io.StringIO(), io.StringIO()

    def alarm(signum, frame):
        what = f"{ALARM} s of CPU" if signum == signal.SIGPROF else f"{WALL} s of wall clock"
        raise Hang(f"uneven {' '.join(argv)[:300]} ran longer than {what}")

    previous = signal.signal(signal.SIGALRM, alarm), signal.signal(signal.SIGPROF, alarm)
    signal.setitimer(signal.ITIMER_PROF, ALARM)  # busy: CPU time of this process
    signal.setitimer(signal.ITIMER_REAL, WALL)  # blocked: wall clock
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = main(argv)
            except SystemExit as exc:  # argparse: --help, usage errors
                code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.setitimer(signal.ITIMER_PROF, 0)
        signal.signal(signal.SIGALRM, previous[0])
        signal.signal(signal.SIGPROF, previous[1])
    return code, out.getvalue(), err.getvalue()


def listing(root: Path) -> dict[str, tuple[int, int]]:
    return {str(p.relative_to(root)): (p.stat().st_size, p.stat().st_mtime_ns) for p in sorted(root.rglob("*"))}


@pytest.mark.slow  # 50 generated inputs, some of which run: 4-16 s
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
    (tmp / "out").mkdir(exist_ok=True)
    (tmp / "cwd").mkdir()
    before = listing(tmp / "out")
    outside = {k: v for k, v in listing(tmp).items() if not k.startswith("out")}
    cwd = os.getcwd()
    os.chdir(tmp / "cwd")
    try:
        code, _, err = call(argv)
    finally:
        os.chdir(cwd)
    event(f"{argv[0] if argv else '-'}: exit {code}")
    assert "Traceback" not in err, err
    after = {k: v for k, v in listing(tmp).items() if not k.startswith("out")}
    assert after == outside, "wrote outside --out"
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
