"""MkDocs hooks (``mkdocs.yml``: ``hooks``): the reference pages generated from the code at build time.

- ``reference/cli.md``: every subcommand's ``--help``, from the argument parser
  (``uneven.cli.build_parser()``);
- ``reference/keys.md``: every scenario key with its unit and default, from what
  ``uneven keys`` prints (the key registry).

Nothing here is copied text: a new option or key is in the next build. The functions
are importable (``tests/test_docs.py`` compares them with the command's output).
"""

from __future__ import annotations

import argparse
import contextlib
import html
import io
import os
import re

CLI_PAGE = "reference/cli.md"
KEYS_PAGE = "reference/keys.md"
#: the width argparse wraps the help at, so that the page does not depend on the terminal of the build
HELP_COLUMNS = "100"


def _subcommands(parser: argparse.ArgumentParser) -> list[tuple[str, str, argparse.ArgumentParser]]:
    """(name, one-line help, parser) of every subcommand, in the order ``uneven --help`` lists them."""
    for action in parser._actions:  # argparse keeps subparsers only here
        if isinstance(action, argparse._SubParsersAction):
            helps = {a.dest: a.help or "" for a in action._choices_actions}
            return [(name, helps.get(name, ""), sub) for name, sub in action.choices.items()]
    return []


def cli_markdown() -> str:
    """The CLI reference page: ``uneven --help`` and each ``uneven COMMAND --help``."""
    old = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = HELP_COLUMNS
    try:
        from uneven.cli import build_parser

        parser = build_parser()
        subcommands = _subcommands(parser)
        out = [
            "# Command-line reference",
            "",
            "Generated at build time from the argument parser (`uneven.cli.build_parser()`): "
            "the text below is what `uneven --help` and `uneven COMMAND --help` print.",
            "",
            "| command | what it does |",
            "|---|---|",
        ]
        out += [f"| [`uneven {name}`](#uneven-{name}) | {_cell(text)} |" for name, text, _ in subcommands]
        out += ["", "## uneven", "", "```text", parser.format_help().rstrip(), "```", ""]
        for name, _, sub in subcommands:
            out += [f"## uneven {name}", "", "```text", sub.format_help().rstrip(), "```", ""]
        return "\n".join(out)
    finally:
        if old is None:
            os.environ.pop("COLUMNS", None)
        else:
            os.environ["COLUMNS"] = old


def keys_output() -> str:
    """What ``uneven keys`` prints."""
    from uneven.cli import main

    buffer = io.StringIO()
    with contextlib.redirect_stdout(buffer):
        status = main(["keys"])
    if status != 0:
        raise RuntimeError(f"uneven keys exited with {status}")
    return buffer.getvalue()


def _cell(text: str) -> str:
    """Plain text as one Markdown table cell (no emphasis, no HTML, no column break)."""
    text = html.escape(text, quote=False)
    return re.sub(r"([\\`*_\[\]|{}])", r"\\\1", text)


def keys_markdown() -> str:
    """The scenario-key reference page: ``uneven keys`` as one table per section."""
    out = [
        "# Scenario keys",
        "",
        "Generated at build time from the key registry: the same keys, units and defaults as "
        "`uneven keys` prints. A key is written `section.key` in `--set` and `--param` "
        "(`controller.kpx=1000`), a `[[disturbance]]` table's key as `disturbance[i].key`. "
        "Units in brackets; keys ending in `_deg` are degrees, `_deg_s` degrees per second.",
    ]
    in_table = False
    for line in keys_output().splitlines():
        if not line.strip():
            continue
        if not line.startswith(" "):
            out += ["", f"## `{line}`", ""]
            in_table = False
            continue
        key, _, doc = line.strip().partition(" ")
        if not in_table:
            out += ["| key | meaning [unit] (default) |", "|---|---|"]
            in_table = True
        out.append(f"| `{key}` | {_cell(doc.strip())} |")
    return "\n".join(out) + "\n"


def on_files(files, config):  # noqa: ANN001, ANN201 (MkDocs' hook signature)
    """Add the generated reference pages to the site."""
    from mkdocs.structure.files import File

    files.append(File.generated(config, CLI_PAGE, content=cli_markdown()))
    files.append(File.generated(config, KEYS_PAGE, content=keys_markdown()))
    return files
