"""Hostile input and damaged files: one test per rule, each fed several cases of its own.

1. text from an input is escaped for every format it is written into (uneven.core.textsafe);
2. only bounded regular files are read (uneven.core.files.read_input), and no reader bypasses it;
3. every number has a finite range checked at load; derived gains are checked where computed;
4. nesting, links, workers and sweep sizes are bounded before any allocation;
5. damaged outputs read back are one line naming the file (animate, sweep --resume);
6. the manifest rule: only what uneven provably wrote is replaced or removed;
7. errors name what the user wrote, decided before work;
8. example-robot-data's files are found without its loaders;
9. the installed versions are the tested ones; a known-bad combination is refused;
10. Ray: --ray local, and a refused token in one line.
"""

from __future__ import annotations

import contextlib
import csv
import html.parser
import io
import json
import os
import re
import signal
import stat
import subprocess
import sys
import time
import tomllib
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from uneven.cli import main
from uneven.core import config as cfg
from uneven.core import files, textsafe
from uneven.core.errors import InputError
from uneven.reports import outdir

SRC = Path(__file__).resolve().parents[1] / "src" / "uneven"

#: the nastiest strings: newlines, quotes, comment and script openers, mathtext, controls, separators, very long
NASTY = [
    "zz\nmassless = true #",
    "a\r\nmass = 999.0",
    'quote " and \\ backslash',
    "'''triple''' \"\"\"triple\"\"\"",
    "x<!--<script>",
    "</script><script>alert(1)</script>",
    "]]> <![CDATA[ & &amp; <x/>",
    "$\\frac{$",
    "$x$ and $$ and \\$",
    "ctrl \x01\x02\x07\x1b[31m\x7f end",
    "tab\tform\ffeed\bback",
    "line\u2028sep\u2029para\x85next",
    "-- double -- dash ---",
    "é ü 漢字 🤖 \u200b zero-width",
    "#" * 10 + "=" * 10,
    "L" * 5000,
]


def run_cli(argv: list[str], timeout: float = 60.0) -> tuple[int, str, str]:
    """``uneven.cli.main(argv)`` in-process under an alarm: exit code, stdout, stderr."""
    out, err = io.StringIO(), io.StringIO()

    def alarm(signum, frame):
        raise TimeoutError(f"uneven {' '.join(argv)} ran longer than {timeout} s")

    previous = signal.signal(signal.SIGALRM, alarm)
    signal.setitimer(signal.ITIMER_REAL, timeout)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = main(argv)
            except SystemExit as exc:
                code = exc.code if isinstance(exc.code, int) else 2
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
    return code, out.getvalue(), err.getvalue()


def refused(argv: list[str], *needles: str, code: int = 2) -> str:
    """Run ``argv``; assert exit ``code`` with one ``uneven: error:`` line holding every needle, no traceback."""
    got, _, err = run_cli(argv)
    assert "Traceback" not in err, err
    lines = [line for line in err.split("\n") if line]
    assert got == code and len(lines) == 1 and lines[0].startswith("uneven: error: "), (got, err)
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])
    return lines[0]


# --- rule 1: text from inputs, escaped per format ------------------------------------------------
class _ScriptText(html.parser.HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.scripts: list[str] = []
        self._in = False

    def handle_starttag(self, tag, attrs):
        self._in = tag == "script"
        if self._in:
            self.scripts.append("")

    def handle_endtag(self, tag):
        self._in = False

    def handle_data(self, data):
        if self._in:
            self.scripts[-1] += data


@pytest.mark.parametrize("text", NASTY, ids=range(len(NASTY)))
def test_every_format_reads_back_the_text_it_was_given(text):
    # TOML: a value reads back equal; a comment stays one comment
    assert tomllib.loads(f"k = {textsafe.toml_string(text)}\n") == {"k": text}
    assert tomllib.loads(f"# {textsafe.toml_comment(text)}\nk = 1\n") == {"k": 1}
    # HTML/JS: the script element holds exactly the JSON, which parses back; the title is text
    payload = textsafe.script_json({"name": text})
    assert not re.search("[<>&\u2028\u2029]", payload)
    page = f"<html><title>{textsafe.html_text(text)}</title><script type='application/json'>{payload}</script>"
    parser = _ScriptText()
    parser.feed(page + "<script>var after = 1;</script></html>")
    assert len(parser.scripts) == 2 and json.loads(parser.scripts[0]) == {"name": text}
    # XML: an attribute reads back (characters XML cannot hold at all are shown as \uXXXX); a comment parses
    back = ET.fromstring(f"<a n={textsafe.xml_attr(text)}><!-- {textsafe.xml_comment(text)} --></a>").get("n")
    assert back == "".join(c if textsafe._xml_char_ok(c) else f"\\u{ord(c):04x}" for c in text)
    # a figure title is drawn literally (no mathtext from an input, one line)
    from matplotlib.figure import Figure

    fig = Figure()
    title = fig.suptitle(textsafe.figure_text(text))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # glyphs missing from the default font
        fig.savefig(io.BytesIO(), format="png")
    shown, math = title._preprocess_math(title.get_text())
    assert not math and shown == textsafe.short(text, textsafe.FIGURE_TEXT)
    # a CSV header cell stays one cell of one line
    buf = io.StringIO()
    csv.writer(buf).writerow([textsafe.csv_header(text), "b"])
    assert list(csv.reader(io.StringIO(buf.getvalue()))) == [[textsafe.one_line(text), "b"]]
    # a terminal line is one line
    assert len(textsafe.one_line(text).split("\n")) == 1 and "\u2028" not in textsafe.one_line(text)


def test_import_urdf_with_hostile_names_writes_a_file_that_reads_back(tmp_path):
    from test_urdf import TOY_URDF
    from uneven.model.robot import load_robot

    for i, evil in enumerate(["zz&#10;massless = true #", "&#10;mass = 999.0", "q&quot;uo&apos;te&#13;", "x&#x1;y"]):
        urdf = tmp_path / f"evil{i}.urdf"
        urdf.write_text(TOY_URDF.replace('"foot"', f'"{evil}"').replace('link="foot"', f'link="{evil}"'))
        for k, name in enumerate(["evil\nname", 'n"a\\me', "ctrl\x01\x7f", "$\\frac{$ <!-- </script>"]):
            out = tmp_path / f"r{i}-{k}.toml"
            code, _, err = run_cli(
                [
                    "import-urdf",
                    str(urdf),
                    "--contact",
                    "sole",
                    "--joints",
                    "ankle,knee,hip",
                    "--name",
                    name,
                    "--out",
                    str(out),
                ]
            )
            assert code == 0, err
            data = tomllib.loads(out.read_text(encoding="utf-8"))
            assert data["name"] == name and not any("massless" in link for link in data["links"])
            robot = load_robot(out)
            assert robot.name == name and not robot.links[0].massless
            assert [link.mass for link in robot.links] == [1.0, 3.0, 5.0, 22.0]


@pytest.mark.slow
def test_hostile_scenario_name_in_the_viewer_and_figures(tmp_path):
    from uneven.reports.viewer import document

    for name in ["x<!--<script>", "</script>", "a\u2028b", "__UNEVEN_TITLE__ /*__UNEVEN_DATA__*/null"]:
        page = document([{"scenario": name}], name)
        parser = _ScriptText()
        parser.feed(page)
        data = [json.loads(s) for s in parser.scripts if s.strip().startswith("{")]
        assert data and data[0]["title"] == name and data[0]["runs"][0]["scenario"] == name
    for i, name in enumerate(["$\\frac{$", "x<!--<script>", "'a\\u2028b'", "'</script>$x$'"]):
        out = tmp_path / f"run{i}"
        code, _, err = run_cli(
            ["run", "rotating-surface", "--set", "duration=0.02", "--set", f"name={name}", "--out", str(out), "--quiet"]
        )
        assert code == 0 and "Traceback" not in err, err
        assert (out / "figure.png").stat().st_size > 0
        parser = _ScriptText()
        parser.feed((out / "animation.html").read_text())
        data = [json.loads(s) for s in parser.scripts if s.strip().startswith("{")]
        import uneven

        assert data[0]["runs"][0]["scenario"] == uneven.load_scenario("rotating-surface", [f"name={name}"]).name


# --- rule 2: only bounded regular files are read ---------------------------------------------
@pytest.fixture
def specials(tmp_path):
    """A FIFO, a device, a link to a device, a directory, an oversized sparse file and a /proc file."""
    fifo = tmp_path / "fifo.toml"
    os.mkfifo(fifo)
    link = tmp_path / "link.toml"
    link.symlink_to("/dev/zero")
    big = tmp_path / "big.toml"
    with open(big, "wb") as f:
        f.truncate(files.LIMITS["urdf"] + files.LIMITS["timeseries.csv"])  # beyond every limit, no disk used
    folder = tmp_path / "folder.toml"
    folder.mkdir()
    return {
        "FIFO": (fifo, "a FIFO"),
        "device": (Path("/dev/zero"), "a character device"),
        "link to a device": (link, "a character device (behind a symbolic link)"),
        "directory": (folder, "a directory"),
        "too large": (big, "more than the limit"),
        "/proc": (Path("/proc/self/environ"), "more than its size says"),
    }


@pytest.mark.parametrize("kind", ["FIFO", "device", "link to a device", "directory", "too large", "/proc"])
def test_only_bounded_regular_files_are_read(tmp_path, specials, kind):
    path, what = specials[kind]
    secret = os.environ.get("HOME", "/root")
    start = time.monotonic()
    line = refused(["run", str(path), "--out", str(tmp_path / "o1")], str(path), what)
    assert secret not in line.replace(str(path), "")
    robot_scenario = tmp_path / "robot-scenario.toml"
    text = (SRC / "scenarios" / "rotating-surface.toml").read_text()
    robot_scenario.write_text(re.sub(r"(?m)^robot = .*$", f'robot = "{path}"', text))
    refused(["run", str(robot_scenario), "--out", str(tmp_path / "o2")], str(path))
    refused(
        ["import-urdf", str(path), "--contact", "a", "--joints", "j", "--name", "n", "--out", str(tmp_path / "r.toml")],
        str(path),
        what,
    )
    motion = ["--set", "disturbance[0].type=support-motion", "--set", "disturbance[0].coordinate=tilt"]
    motion += ["--set", "disturbance[0].shape=csv", "--set", f"disturbance[0].file={path}"]
    if kind != "directory":  # a directory is not "an existing file" to the scenario already
        refused(["run", "rotating-surface", *motion, "--out", str(tmp_path / "o3")], path.name)
    assert time.monotonic() - start < 30
    assert not any((tmp_path / d).exists() for d in ("o1", "o2", "o3", "r.toml"))


def test_secrets_are_never_quoted(tmp_path):
    secret = tmp_path / "secret.csv"
    secret.write_text("root:$6$s3cr3tHASH:19000:0:99999:7:::\nline2\n")
    motion = ["--set", "disturbance[0].type=support-motion", "--set", "disturbance[0].coordinate=tilt"]
    motion += ["--set", "disturbance[0].shape=csv", "--set", f"disturbance[0].file={secret}"]
    line = refused(["run", "rotating-surface", *motion, "--out", str(tmp_path / "o")], str(secret), "row 1")
    assert "$6$" not in line and "19000" not in line and "99999" not in line
    secret.write_text("t,value\n0,0\n1,s3cr3tHASH-and-more-and-more-and-more-and-more-and-more-and-more\n")
    line = refused(["run", "rotating-surface", *motion, "--out", str(tmp_path / "o")], "row 3")
    assert "and-more-and-more-and-more-and-more-and-more" not in line


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["FIFO", "device", "link to a device"])
def test_special_files_as_out_are_refused(tmp_path, specials, kind):
    path = specials[kind][0]
    run_dir = tmp_path / "run"
    assert run_cli(["run", "rotating-surface", "--set", "duration=0.02", "--out", str(run_dir), "--quiet"])[0] == 0
    for argv in (
        ["run", "rotating-surface", "--out", str(path)],
        ["animate", str(run_dir), "--out", str(path), "--overwrite"],
        ["export-mjcf", "rotating-surface", str(path), "--overwrite"],
        ["import-urdf", "x.urdf", "--contact", "a", "--joints", "j", "--name", "n", "--out", str(path), "--overwrite"],
        ["sweep", "rotating-surface", "--param", "initial.phi_deg=90:91:2", "--out", str(path), "--workers", "1"],
    ):
        refused(argv, str(path), specials[kind][1].split(" (")[0])


def test_every_reader_goes_through_read_input():
    """No module of the package opens a file for reading except through uneven.core.files."""
    allowed = {
        "core/files.py",  # the one place
        "reports/outdir.py",  # hashes files it lists (regular files, checked by lstat first)
        "reports/video_files.py",  # a regular file's first and last MiB (lstat first)
        "reports/viewer/__init__.py",  # the package's own template
        "reports/viewer3d/__init__.py",  # the package's own template and bundle
        "studies/sweep/row.py",  # /proc/self/statm: memory of this process
    }
    readers = re.compile(
        r"read_text\(|read_bytes\(|tomllib\.load\(|json\.load\(|np\.loadtxt|buildModelFromUrdf|buildGeomFromUrdf\(|from_xml_path"
    )
    write_mode = re.compile(r"""["'](w|wb|a|ab|x|w\+|r\+b)["']""")
    found = []
    for path in sorted(SRC.rglob("*.py")):
        rel = path.relative_to(SRC).as_posix()
        if rel in allowed:
            continue
        for number, line in enumerate(path.read_text().splitlines(), start=1):
            code = line.split("  #")[0]
            if "``" in code:  # a docstring naming a function
                continue
            opens = (
                re.search(r"(?<![.\w])open\(|\.open\(", code)
                and "os.open(" not in code
                and "BytesIO(" not in code  # bytes in memory
                and not write_mode.search(code)
            )
            table = "pq.read_table(" in code and "BufferReader" not in code
            if readers.search(code) or opens or table:
                found.append(f"{rel}:{number}: {line.strip()}")
    assert found == [], found


# --- rule 3: numbers have finite ranges --------------------------------------------------------
HUGE = "1" + "0" * 400
LONG = "7" * 5000


@pytest.mark.parametrize(
    ("setting", "key"),
    [
        (f"initial.phi_deg={HUGE}", "initial.phi_deg"),
        (f"duration={LONG}", "duration"),
        (f"substeps={2**70}", "substeps"),
        (f"max_samples={2**60}", "max_samples"),
        (f"initial.theta_deg=[0, {HUGE}, 0]", "initial.theta_deg"),
        ("controller.type=joint-pd", "controller.natural_frequency"),
        ("controller.type=wbc-qp", "controller.damping_ratio"),
        ("disturbance[0].type=sensor-noise", None),
    ],
)
def test_numbers_out_of_range_are_bad_input_naming_the_key(tmp_path, setting, key):
    if key is None:  # an integer key of a list entry: the seed of a noise model
        argv = ["--set", setting, "--set", f"disturbance[0].seed={HUGE}"]
        key = "disturbance[0].seed"
    elif setting.startswith("controller.type"):  # automatic gains from a huge natural frequency or damping ratio
        argv = ["--set", setting, "--set", f"{key}={'1e300' if 'frequency' in key else '1e307'}"]
    else:
        argv = ["--set", setting]
    line = refused(["run", "rotating-surface", *argv, "--out", str(tmp_path / "o")], key)
    assert len(line) < 600
    import uneven

    with pytest.raises(InputError, match=re.escape(key)):
        uneven.run("rotating-surface", overrides=argv[1::2])


def test_robot_file_numbers_out_of_range(tmp_path):
    text = (SRC / "model" / "robots" / "tamegaya-table1.toml").read_text()
    for value, key in [(HUGE, "links[0].mass"), (LONG, "64 bits"), ("1e400", "links[0].mass")]:
        robot = tmp_path / "r.toml"
        robot.write_text(re.sub(r"(?m)^mass = .*$", f"mass = {value}", text, count=1))
        scenario = tmp_path / "s.toml"
        base = (SRC / "scenarios" / "rotating-surface.toml").read_text()
        scenario.write_text(re.sub(r"(?m)^robot = .*$", 'robot = "r.toml"', base))
        refused(["run", str(scenario), "--out", str(tmp_path / "o")], str(robot), key)


def _choice_keys(model: str) -> list[str]:
    """Every choice-valued key of a model's plain sections, with the type selectors of support and controller."""
    from uneven.scenarios.keys import SCHEMA

    keys = {"model", "support.type", "controller.type"}
    for section, fields in SCHEMA.items():
        plain = section.split(" (")[0]
        applies = ("model = 'spatial'" in section) == (model == "spatial") or " (" not in section
        if applies and " (type" not in section and ", type" not in section and "|" not in section:
            keys |= {f"{plain}.{k}".lstrip(".") for k, f in fields.items() if f.kind == "choice"}
    return sorted(keys)


@pytest.mark.parametrize("scenario, model", [("rotating-surface", "planar"), ("talos-seesaw", "spatial")])
def test_a_list_or_table_where_a_name_is_chosen_is_one_line(scenario, model):
    """A choice key given a list or a table (unhashable: a registry lookup would raise TypeError) is refused."""
    keys = _choice_keys(model)
    assert {"model", "support.type", "controller.type", "engine" if model == "planar" else "robot.urdf"} & set(keys)
    for key in keys:
        for value in ("[0,0,170]", "{a = 1}"):
            refused(["run", scenario, "--set", f"{key}={value}", "--out", "/nonexistent/never", "--quiet"], key)


# --- rule 4: structure has bounds ----------------------------------------------------------------
@pytest.mark.parametrize(
    "text",
    [
        "x = " + "[" * 5000 + "]" * 5000,
        "x = " + "{a = " * 3000 + "1" + "}" * 3000,
        "[" + ".".join(["a"] * 2000) + "]\nb = 1",
        "x = " + "[" * 40 + "1" + "]" * 40,
        "a" + ".a" * 100 + " = 1",
    ],
    ids=["arrays", "inline-tables", "table-header", "just-too-deep", "dotted-key"],
)
def test_nesting_is_bounded_before_parsing(tmp_path, text):
    path = tmp_path / "deep.toml"
    path.write_text(text)
    refused(["run", str(path), "--out", str(tmp_path / "o")], str(path), f"at most {cfg.MAX_DEPTH} nested")
    refused(["run", "rotating-surface", "--set", text.replace("\n", " ").replace("x = ", "initial.phi_deg=", 1)])


@pytest.mark.slow
def test_links_workers_and_sweep_sizes_are_bounded(tmp_path):
    links = "".join(
        f'[[links]]\nname = "l{i}"\nmass = 1.0\nlength = 0.1\ncom = 0.05\ninertia = 0.01\n' for i in range(3000)
    )
    joints = "".join(f'[[joints]]\nname = "j{i}"\n' for i in range(2999))
    robot = tmp_path / "r.toml"
    robot.write_text(f'name = "many"\n{links}{joints}')
    scenario = tmp_path / "s.toml"
    scenario.write_text(
        re.sub(r"(?m)^robot = .*$", 'robot = "r.toml"', (SRC / "scenarios" / "rotating-surface.toml").read_text())
    )
    refused(["run", str(scenario), "--out", str(tmp_path / "o")], "at most 64 links")
    urdf = tmp_path / "many.urdf"
    urdf.write_text("<robot name='m'>" + "".join(f"<link name='l{i}'/>" for i in range(1500)) + "</robot>")
    refused(
        [
            "import-urdf",
            str(urdf),
            "--contact",
            "l0",
            "--joints",
            "j",
            "--name",
            "m",
            "--out",
            str(tmp_path / "m.toml"),
        ],
        "at most 1000 links",
    )
    sweep = ["sweep", "rotating-surface", "--out", str(tmp_path / "S"), "--quiet"]
    refused([*sweep, "--param", "initial.phi_deg=90:91:2", "--workers", "10000"], "--workers", "per core")
    refused([*sweep, "--param", "initial.phi_deg=90:91:2", "--workers", "0"], "--workers")
    start = time.monotonic()
    refused([*sweep, "--param", "initial.phi_deg=80:100:1000000000", "--max-runs", "1000000000"], "--max-runs")
    refused([*sweep, "--param", "initial.phi_deg=80:100", "--random", "1000000000", "--seed", "1"], "--max-runs")
    refused([*sweep, "--param", "initial.phi_deg=80:100", "--random", "10", "--seed", str(2**200)], "--seed")
    assert time.monotonic() - start < 20
    assert not (tmp_path / "S").exists()


# --- rule 5: damaged outputs read back -------------------------------------------------------------
@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("runs") / "run"
    assert run_cli(["run", "rotating-surface", "--set", "duration=0.05", "--out", str(out), "--quiet"])[0] == 0
    return out


DELETE = object()


@pytest.mark.slow
@pytest.mark.parametrize(
    ("path", "value", "needle"),
    [
        (("scenario",), DELETE, "scenario is missing"),
        (("robot",), DELETE, "robot is missing"),
        (("robot", "links"), DELETE, "robot.links is missing"),
        (("robot", "links"), "x", "robot.links is 'x'"),
        (("robot", "links", 0, "mass"), DELETE, "robot's links or joints"),
        (("robot", "links", 1, "mass"), "x", "robot.links[1].mass"),
        (("robot", "links", 1, "mass"), -1.0, "its robot is not valid"),
        (("robot", "joints", 0, "bogus"), 1, "robot's links or joints"),
        (("scenario", "support", "type"), "nosuch", "scenario.support"),
        (("scenario", "controller", "x_gd"), "far", "scenario.controller.x_gd"),
        (("events",), "none", "events"),
        (("robot", "name"), 7, "robot.name"),
    ],
)
def test_animate_on_an_edited_run_json(tmp_path, run_dir, path, value, needle):
    import shutil

    d = tmp_path / "d"
    shutil.copytree(run_dir, d)
    record = json.loads((d / "run.json").read_text())
    node = record
    for k in path[:-1]:
        node = node[k]
    if value is DELETE:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    (d / "run.json").write_text(json.dumps(record))
    refused(["animate", str(d), "--fps", "5"], str(d / "run.json"), needle)


@pytest.mark.parametrize(
    ("edit", "needle"),
    [
        (lambda t: t[: len(t) // 2], "not JSON"),
        (lambda t: "[1, 2]", "scenario is missing"),
        (lambda t: "[" * 100000, "nested too deep"),
    ],
)
def test_animate_on_a_truncated_run_json(tmp_path, run_dir, edit, needle):
    import shutil

    d = tmp_path / "d"
    shutil.copytree(run_dir, d)
    (d / "run.json").write_text(edit((d / "run.json").read_text()))
    refused(["animate", str(d), "--fps", "5"], "run.json", needle)


@pytest.mark.parametrize(
    ("edit", "needle"),
    [
        (lambda rows: [r[:3] + r[4:] for r in rows], "column phi is missing"),
        (lambda rows: [rows[0], rows[1][:3] + ["abc"] + rows[1][4:], *rows[2:]], "row 2, column phi"),
        (lambda rows: [rows[0], rows[1], [rows[1][0], *rows[2][1:]], *rows[3:]], "column t does not increase"),
        (lambda rows: [rows[0], rows[1][:1] + ["nan"] + rows[1][2:]], "not a finite number"),
        (lambda rows: [rows[0]], "at least one sample"),
        (lambda rows: [[c.replace("mode", "m") for c in rows[0]], *rows[1:]], "column mode is missing"),
    ],
)
def test_animate_on_an_edited_timeseries(tmp_path, run_dir, edit, needle):
    import shutil

    d = tmp_path / "d"
    shutil.copytree(run_dir, d)
    rows = list(csv.reader(io.StringIO((d / "timeseries.csv").read_text())))
    buf = io.StringIO()
    csv.writer(buf).writerows(edit(rows))
    (d / "timeseries.csv").write_text(buf.getvalue())
    refused(["animate", str(d), "--fps", "5"], "timeseries.csv", needle)


SWEEP = ["sweep", "rotating-surface", "--param", "initial.phi_deg=90:91:3", "--set", "duration=0.02", "--workers", "1"]


@pytest.fixture(scope="module")
def sweep_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweeps") / "S"
    assert run_cli([*SWEEP, "--out", str(out), "--quiet"])[0] == 0
    return out


def _interrupted_copy(sweep_dir, tmp_path):
    """A copy of the sweep as if interrupted after its rows were journalled (state, journal present)."""
    import shutil

    import pyarrow.parquet as pq

    d = tmp_path / "S"
    shutil.copytree(sweep_dir, d)
    rows = pq.read_table(d / "results.parquet").to_pylist()
    (d / "rows.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    info = json.loads((d / "sweep.json").read_text())
    info["state"] = "interrupted"
    (d / "sweep.json").write_text(json.dumps(info))
    return d


@pytest.mark.slow
@pytest.mark.parametrize(
    ("damage", "resumable", "needle"),
    [
        ("journal-garbled", True, "rows.jsonl: damaged: line 2 is not JSON"),
        ("journal-bad-row", True, "not a run of this sweep"),
        ("journal-bad-status", True, "status"),
        ("parquet-text", True, "results.parquet: damaged: not a Parquet table"),
        ("parquet-columns", True, "its columns are not the sweep's"),
        ("sweep-json-truncated", False, "sweep.json: damaged: not JSON"),
        ("sweep-json-columns", False, "columns or total_runs"),
    ],
)
def test_sweep_resume_on_damaged_files(tmp_path, sweep_dir, damage, resumable, needle):
    import pyarrow as pa
    import pyarrow.parquet as pq

    from uneven.studies.sweep.store import read_results

    d = _interrupted_copy(sweep_dir, tmp_path)
    journal = (d / "rows.jsonl").read_text().splitlines(keepends=True)
    if damage == "journal-garbled":
        (d / "rows.jsonl").write_text(journal[0] + '{"run_index": 1, "sta\n' + "".join(journal[2:]))
    elif damage == "journal-bad-row":
        (d / "rows.jsonl").write_text(journal[0] + json.dumps({**json.loads(journal[1]), "run_index": 99}) + "\n")
    elif damage == "journal-bad-status":
        (d / "rows.jsonl").write_text(journal[0] + json.dumps({**json.loads(journal[1]), "status": "<b>"}) + "\n")
    elif damage == "parquet-text":
        (d / "results.parquet").write_text("not parquet at all\n")
        (d / "rows.jsonl").write_text(journal[0])
    elif damage == "parquet-columns":
        pq.write_table(pa.table({"a": [1]}), d / "results.parquet")
        (d / "rows.jsonl").write_text(journal[0])
    elif damage == "sweep-json-truncated":
        text = (d / "sweep.json").read_text()
        (d / "sweep.json").write_text(text[: len(text) // 3])
    elif damage == "sweep-json-columns":
        info = json.loads((d / "sweep.json").read_text())
        info["columns"] = "gone"
        (d / "sweep.json").write_text(json.dumps(info))
    with pytest.raises(InputError) as exc:
        read_results(d)
    assert needle in str(exc.value) and "\n" not in str(exc.value)
    if resumable:
        assert "--resume" in str(exc.value)
        code, out, err = run_cli([*SWEEP, "--out", str(d), "--quiet", "--resume"])
        assert code == 0 and "Traceback" not in err and needle.split(": damaged")[-1].strip(": ") in err, err
        assert "sweep of 3 runs" in out and read_results(d).num_rows == 3
    else:
        line = refused([*SWEEP, "--out", str(d), "--quiet", "--resume"], str(d / "sweep.json"), needle)
        assert "--overwrite" in line


# --- rule 6: only what uneven provably wrote is replaced -----------------------------------------
@pytest.mark.slow
def test_overwrite_refuses_links_empty_directories_and_look_alike_temporaries(tmp_path):
    out = tmp_path / "run"
    base = ["run", "rotating-surface", "--set", "duration=0.02", "--out", str(out), "--quiet"]
    assert run_cli(base)[0] == 0
    cases = {
        "link.txt": lambda p: p.symlink_to(tmp_path / "elsewhere.txt"),
        "linkdir": lambda p: p.symlink_to(tmp_path),
        "emptydir": lambda p: p.mkdir(),
        ".run.json.tmp-notes": lambda p: p.write_text("mine"),
        ".timeseries.csv.tmp-999999-mine": lambda p: p.write_text("mine"),
        ".run.json.tmp-999999-abcdefgh": lambda p: p.symlink_to(tmp_path / "x"),
        "pipe": lambda p: os.mkfifo(p),
    }
    (tmp_path / "elsewhere.txt").write_text("keep me")
    for name, make in cases.items():
        make(out / name)
        refused([*base, "--overwrite"], str(out), name)
        assert os.path.lexists(out / name)
        p = out / name
        if p.is_dir() and not p.is_symlink():
            p.rmdir()
        else:
            p.unlink()
    assert run_cli([*base, "--overwrite"])[0] == 0
    assert (tmp_path / "elsewhere.txt").read_text() == "keep me"
    for name in (outdir.MANIFEST, outdir.LOCK):  # a FIFO named like uneven's own files is refused, never read
        saved = (out / name).read_bytes() if (out / name).exists() else None
        (out / name).unlink(missing_ok=True)
        os.mkfifo(out / name)
        refused([*base, "--overwrite"], str(out))
        (out / name).unlink()
        if saved is not None:
            (out / name).write_bytes(saved)


@pytest.mark.slow
def test_single_output_files_are_replaced_only_unchanged(tmp_path):
    run_dir = tmp_path / "run"
    assert run_cli(["run", "rotating-surface", "--set", "duration=0.02", "--out", str(run_dir), "--quiet"])[0] == 0
    notes = tmp_path / "notes.txt"
    notes.write_text("my notes: written by uneven animate, and written by uneven export-mjcf; sha256=" + "0" * 64)
    refused(
        ["animate", str(run_dir), "--out", str(notes), "--overwrite", "--fps", "5"], str(notes), "not written by uneven"
    )
    refused(["export-mjcf", "rotating-surface", str(notes), "--overwrite"], str(notes), "not written by uneven")
    scene = tmp_path / "scene.xml"
    assert run_cli(["export-mjcf", "rotating-surface", str(scene)])[0] == 0
    assert run_cli(["export-mjcf", "rotating-surface", str(scene), "--overwrite"])[0] == 0  # unchanged: replaced
    scene.write_text(scene.read_text().replace("<mujoco", "<mujoco ", 1))  # a hand edit
    refused(["export-mjcf", "rotating-surface", str(scene), "--overwrite"], "edited since")
    dangling = tmp_path / "dangling.xml"
    dangling.symlink_to(tmp_path / "nowhere.xml")
    refused(["export-mjcf", "rotating-surface", str(dangling), "--overwrite"], "symbolic link")
    assert dangling.is_symlink() and not (tmp_path / "nowhere.xml").exists()
    fake_gif = tmp_path / "a.gif"
    fake_gif.write_text("written by uneven animate")
    refused(["animate", str(run_dir), "--out", str(fake_gif), "--overwrite", "--fps", "5"], "not written by uneven")


def test_stale_temporaries_are_removed_only_when_provably_uneven(tmp_path):
    user_dir = tmp_path / ".out.tmp-999999-abcdefgh"
    user_dir.mkdir()
    (user_dir / "thesis.tex").write_text("mine")
    user_file = tmp_path / ".out.tmp-999999-mine"
    user_file.write_text("mine")
    killed = tmp_path / ".out.tmp-999998-zyxwvuts"
    killed.mkdir()
    (killed / outdir.INCOMPLETE).write_text("uneven run, process 999998\n")
    outdir.clean_stale(tmp_path, "out")
    assert (user_dir / "thesis.tex").read_text() == "mine" and user_file.read_text() == "mine"
    assert not killed.exists()


# --- rule 7: errors name what the user wrote, decided before work --------------------------------
def test_refusals_name_the_key_and_come_before_work(tmp_path, monkeypatch):
    o = str(tmp_path / "o")
    refused(
        ["run", "human-rotating-surface", "--set", "initial.theta_deg=[-5, 150, -5]", "--out", o],
        "initial.theta_deg",
        "outside",
    )
    refused(
        ["run", "rotating-surface", "--set", "robot_options.angle_upper_deg=[10, 10, 10]", "--out", o],
        "initial.theta_deg",
    )
    refused(["run", "jointed-toe", "--set", "robot_options.angle_upper_deg=[10, 5, 10]", "--out", o], "entry 1")
    monkeypatch.chdir(tmp_path)
    for target in (".", "./", "/", str(tmp_path), ".."):
        start = time.monotonic()
        refused(["run", "rotating-surface", "--out", target], "cannot replace")
        refused(["sweep", "rotating-surface", "--param", "initial.phi_deg=90:91:2", "--out", target], "cannot replace")
        assert time.monotonic() - start < 15
    assert list(tmp_path.iterdir()) == []
    bom = tmp_path / "bom.toml"
    bom.write_bytes(b"\xef\xbb\xbf" + (SRC / "scenarios" / "rotating-surface.toml").read_bytes())
    import uneven

    assert uneven.load_scenario(str(bom)).name == "rotating-surface"


def test_import_urdf_names_the_target_and_follows_the_umask(tmp_path, monkeypatch):
    import errno
    import tempfile

    from test_urdf import TOY_URDF

    urdf = tmp_path / "toy.urdf"
    urdf.write_text(TOY_URDF)
    args = ["import-urdf", str(urdf), "--contact", "sole", "--joints", "ankle,knee,hip", "--name", "toy"]
    old = os.umask(0o027)
    try:
        assert run_cli([*args, "--out", str(tmp_path / "a.toml")])[0] == 0
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "a.toml").stat().st_mode) == 0o640

    def full(*a, **k):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(tmp_path / ".b.toml.tmp-1-abcdefgh"))

    monkeypatch.setattr(tempfile, "mkstemp", full)
    line = refused([*args, "--out", str(tmp_path / "b.toml")], code=3)
    assert line == f"uneven: error: cannot write the robot file {tmp_path / 'b.toml'}: No space left on device"


def test_compare_help_and_interrupt(tmp_path, monkeypatch, capsys):
    code, out, _ = run_cli(["compare", "--help"])
    assert code == 0 and "--overwrite" not in out.replace("there is no --overwrite", "")
    for name in ("basin.csv", "compare.json", "compare.png", "results.parquet", "runs/T/"):
        assert name in out
    from uneven.studies import compare

    real = compare.run_sweep
    calls = []

    def second_is_interrupted(*a, **k):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(*a, **k)

    monkeypatch.setattr(compare, "run_sweep", second_is_interrupted)
    out_dir = tmp_path / "C"
    argv = [
        "compare",
        "rotating-surface",
        "--controllers",
        "inertial-coupling,joint-pd",
        "--param",
        "initial.phi_deg=90:91:2",
    ]
    argv += ["--set", "duration=0.02", "--out", str(out_dir), "--workers", "1", "--backend", "processes", "--quiet"]
    code, _, err = run_cli(argv)
    assert code == 130 and "no output was written" not in err
    assert "--workers 1 --backend processes --resume" in err and str(out_dir) in err


@pytest.mark.slow
def test_killed_sweep_workers_print_no_traceback(tmp_path):
    out = tmp_path / "S"
    argv = [sys.executable, "-m", "uneven.cli", "sweep", "rotating-surface", "--param", "initial.phi_deg=85:95:40"]
    argv += ["--set", "duration=2", "--engine", "python", "--workers", "2", "--backend", "processes", "--out", str(out)]
    argv += ["--quiet"]
    proc = subprocess.Popen(
        argv, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, env={**os.environ, "OMP_NUM_THREADS": "1"}
    )
    deadline = time.monotonic() + 120
    while not (out / "rows.jsonl").exists() or not (out / "rows.jsonl").stat().st_size:
        assert time.monotonic() < deadline and proc.poll() is None
        time.sleep(0.2)
    proc.kill()
    err = proc.stderr.read().decode()  # EOF once every worker (holding the pipe) is gone too
    proc.wait()
    assert "Traceback" not in err and "BrokenPipeError" not in err, err


# --- rule 8: example-robot-data without its loaders ----------------------------------------------
def test_robot_files_are_found_without_the_loaders(monkeypatch):
    from uneven.model import erd
    from uneven.model.urdf import resolve_urdf

    monkeypatch.setitem(sys.modules, "example_robot_data", None)  # as with example-robot-data 6 alone
    monkeypatch.setitem(sys.modules, "example_robot_data.robots_loader", None)
    for name in ("talos", "romeo"):
        path = resolve_urdf(f"example-robot-data:{name}")
        assert path.is_file() and path.suffix == ".urdf" and "share/example-robot-data/robots" in path.as_posix()
    assert set(erd.known_robots()) >= {"talos", "romeo"}
    with pytest.raises(InputError, match="NAME one of: .*talos"):
        resolve_urdf("example-robot-data:nosuch")
    from importlib import metadata

    def missing(dist):
        raise metadata.PackageNotFoundError(dist)

    erd.robots_root.cache_clear()
    monkeypatch.setattr(erd.metadata, "files", missing)
    try:
        with pytest.raises(InputError, match=r"pip install 'uneven\[robots\]'"):
            resolve_urdf("example-robot-data:talos")
    finally:
        erd.robots_root.cache_clear()


def test_each_extra_resolves_its_own_requirements():
    project = tomllib.loads((SRC.parents[1] / "pyproject.toml").read_text())["project"]
    robots = project["optional-dependencies"]["robots"]
    assert any(r.startswith("example-robot-data") for r in robots)
    # the loaders are not needed: no module of uneven imports them unguarded
    for path in SRC.rglob("*.py"):
        for line in path.read_text().splitlines():
            if "example_robot_data" in line and "import" in line:
                assert path.name == "erd.py", (path, line)


# --- rule 9: the installed versions are the tested ones -------------------------------------------
def test_installed_versions_satisfy_the_core_requirements():
    from importlib import metadata

    from packaging.requirements import Requirement

    project = tomllib.loads((SRC.parents[1] / "pyproject.toml").read_text())["project"]
    pin = [Requirement(r) for r in project["dependencies"] if r.startswith("pin")]
    assert [str(r.specifier) for r in pin] == ["<4.1,>=4.0"]
    for text in project["dependencies"]:
        req = Requirement(text)
        assert req.specifier.contains(metadata.version(req.name), prereleases=True), (req, metadata.version(req.name))


def test_known_bad_combinations_are_refused(monkeypatch):
    from uneven import ocp

    versions = {"pin": (4, 1, 0), "crocoddyl": (3, 2, 1), "mim-solvers": None}
    monkeypatch.setattr(ocp, "_version", lambda dist: versions.get(dist))
    with pytest.raises(
        ocp.IncompatibleVersionsError, match=r"crocoddyl 3\.2\.1 is built for Pinocchio 4\.0.*pin 4\.1\.0"
    ):
        ocp.check_versions()
    versions.update({"crocoddyl": None, "mim-solvers": (0, 3, 0)})
    with pytest.raises(ocp.IncompatibleVersionsError, match="mim-solvers 0.3.0"):
        ocp.check_versions()
    versions.update({"pin": (4, 0, 0)})
    ocp.check_versions()  # the tested series
    versions.update({"pin": (4, 1, 0), "mim-solvers": (0, 4, 0), "crocoddyl": (3, 3, 0)})
    ocp.check_versions()  # wheels that follow


# --- rule 10: Ray for a user --------------------------------------------------------------------
def test_a_refused_ray_token_is_one_line(monkeypatch):
    ray = pytest.importorskip("ray")
    from uneven.studies.sweep.backends.base import BackendError
    from uneven.studies.sweep.backends.ray_backend import RayBackend

    class AuthenticationError(Exception):
        pass

    def refuse(**kwargs):
        raise AuthenticationError("Token authentication is enabled but the authentication token is invalid")

    monkeypatch.setattr(ray, "init", refuse)
    with pytest.raises(BackendError) as exc:
        RayBackend("127.0.0.1:6379")
    assert "refused this client's authentication (Token authentication is enabled but" in str(exc.value)
    assert "): set RAY_AUTH_TOKEN to the cluster's token" in str(exc.value)
    assert "--ray local" in str(exc.value) and "\n" not in str(exc.value)


@pytest.mark.slow
def test_ray_local_starts_and_stops_a_private_head(tmp_path):
    """Twice in one process: each private head has its own token, and Ray (which caches the token it read first
    for the whole process) is made to read the new one; the earlier token would be refused."""
    pytest.importorskip("ray")
    before = os.environ.get("RAY_AUTH_TOKEN")
    heads = set(Path("/tmp").glob("uneven-ray-*"))
    for attempt in ("first", "second"):
        out = tmp_path / attempt
        code, stdout, err = run_cli([*SWEEP[:-2], "--ray", "local", "--out", str(out), "--quiet"], timeout=600)
        assert code == 0, (attempt, err)
        assert "private Ray head at 127.0.0.1:" in stdout and "sweep of 3 runs" in stdout
        assert os.environ.get("RAY_AUTH_TOKEN") == before  # the private token lived only while the head did
        assert set(Path("/tmp").glob("uneven-ray-*")) == heads  # its directory is removed when it stops


# --- the limits page ---------------------------------------------------------------------------
def test_limits_page_matches_the_code():
    """docs/limits.md states the bounds the code enforces (each number read from its constant)."""
    from uneven.core.files import MAX_CSV_ROWS
    from uneven.model.robot import MAX_LINKS
    from uneven.model.urdf import MAX_URDF_LINKS
    from uneven.reports.animate import MAX_FRAMES
    from uneven.reports.video_files import FPS_RANGE
    from uneven.scenarios.keys import MAX_SAMPLES, MAX_STEPS
    from uneven.scenarios.overrides import MAX_OVERRIDE
    from uneven.studies.sweep.backends import MAX_WORKERS_PER_CORE
    from uneven.studies.sweep.spec import MAX_RUNS, MAX_RUNS_LIMIT

    page = (SRC.parents[1] / "docs" / "limits.md").read_text()
    readme = (SRC.parents[1] / "README.md").read_text()
    assert "(docs/limits.md)" in readme
    mib = {kind: f"{n // files.MIB} {'GiB' if n >= 1024 * files.MIB else 'MiB'}" for kind, n in files.LIMITS.items()}
    mib = {k: v.replace("1024 GiB", "1 GiB") for k, v in mib.items()}
    for kind in ("scenario", "robot", "urdf", "csv"):
        row = next(line for line in page.splitlines() if f"(kind `{kind}`)" in line)
        assert f"at most {mib[kind]}" in row, (kind, row)
    for number in (MAX_URDF_LINKS, MAX_CSV_ROWS, cfg.MAX_DEPTH, cfg.MAX_TEXT, MAX_OVERRIDE, MAX_LINKS, MAX_SAMPLES):
        assert f" {number} " in page or f" {number})" in page or f"({number})" in page, number
    assert f"(default {MAX_STEPS})" in page and f"(default {MAX_RUNS})" in page
    assert f"at most {MAX_RUNS_LIMIT}" in page and f"1 to {MAX_WORKERS_PER_CORE} per core" in page
    assert f"{FPS_RANGE[0]} to {FPS_RANGE[1]} frames per second, at most {MAX_FRAMES} frames" in page
    assert cfg.INT_HIGH == 2**53 and "2^53" in page
