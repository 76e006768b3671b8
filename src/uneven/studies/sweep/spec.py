"""What a sweep runs: the scenario, the swept parameters and how their values are chosen.

Run order (the ``run_index`` of each point) is deterministic:

- **grid** (every ``--param`` has a COUNT): the Cartesian product of the
  parameters' values ``numpy.linspace(START, STOP, COUNT)``, in the order the
  ``--param`` options are given, the *last* one varying fastest (row-major,
  like :func:`itertools.product`). ``run_index`` counts from 0.
- **random** (``--random N --seed S``): ``numpy.random.default_rng(S).uniform(
  START, STOP, size=(N, P))`` with one column per ``--param`` in the order
  given; row ``i`` is run ``i``.

Points are validated with the scenario's own validation before any run, so a
bad key or value fails at once with the :class:`~uneven.core.errors.InputError`
message, naming the ``--param`` option it came from: every point of a sweep of
at most :data:`FULL_VALIDATION` runs; for a larger one, a representative set
(every corner of the parameter box, up to :data:`VALUES_PER_PARAM` values of
each parameter with the others at their first value, and the first and last
points), so that validation takes seconds. A point of a large sweep that is
still invalid (a combination of values) becomes a row with reason ``error``.

Size guard: a sweep of more than ``max_runs`` runs (default :data:`MAX_RUNS`,
``--max-runs N`` on the command line) is refused before anything is expanded.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from uneven.core.errors import InputError
from uneven.scenarios.load import load_scenario, with_overrides
from uneven.scenarios.overrides import absolute_controller_type
from uneven.scenarios.schema import Scenario
from uneven.studies.sweep.params import Param, parse_param, point_overrides

#: default bound on the number of runs of one sweep (--max-runs)
MAX_RUNS = 100_000
#: --max-runs itself is at most this: the points and their rows are held in memory, so larger is refused first
MAX_RUNS_LIMIT = 1_000_000
#: --seed is below this
SEED_LIMIT = 2**128
#: sweeps of at most this many runs have every point validated before any run
FULL_VALIDATION = 1_000
#: in a larger sweep, at most this many values of each parameter are validated
VALUES_PER_PARAM = 100
#: ... and every corner of the parameter box when there are at most this many parameters
MAX_CORNER_PARAMS = 8


class Task(NamedTuple):
    """One run of a sweep, self-contained so that any worker can rebuild it.

    Attributes:
        index: run index (position in the deterministic order).
        scenario: built-in scenario name or absolute path of a scenario file.
        overrides: ``--set`` overrides, the sweep's own last.
        values: swept value of each parameter column [unit of its key].
        fixed: how many of ``overrides`` (the first ones) are the same for every point of the sweep.
    """

    index: int
    scenario: str
    overrides: tuple[str, ...]
    values: dict[str, float]
    fixed: int = 0


@dataclass(frozen=True)
class SweepSpec:
    """A sweep as given on the command line.

    Attributes:
        scenario: built-in scenario name or path of a scenario file.
        params: the swept parameters, in the order given.
        overrides: fixed ``--set KEY=VALUE`` overrides applied to every run.
        random: number of random samples, or ``None`` for a grid.
        seed: seed of the random sampling (required with ``random``).
        max_runs: size guard: most runs the sweep may have (not part of the sweep's identity).
    """

    scenario: str
    params: tuple[Param, ...]
    overrides: tuple[str, ...] = ()
    random: int | None = None
    seed: int | None = None
    max_runs: int = MAX_RUNS

    def __post_init__(self) -> None:
        # a controller file named relative to the current directory: absolute, for workers that run elsewhere
        object.__setattr__(self, "overrides", absolute_controller_type(self.overrides))
        if not self.params:
            raise InputError("uneven sweep", "--param", None, "at least one --param KEY=START:STOP:COUNT")
        for i, p in enumerate(self.params):
            for q in self.params[:i]:
                if p.overlaps(q):
                    raise InputError(
                        p.source,
                        p.column,
                        p.text,
                        f"each KEY or list entry swept by one --param only ({q.column} is already swept by "
                        f"--param {q.text}; entries that share a value are swept as one KEY[i,j])",
                    )
            if (p.count is None) != (self.random is not None):
                raise InputError(
                    p.source, p.column, p.text, "KEY=START:STOP:COUNT for a grid, KEY=START:STOP with --random"
                )
        if self.random is not None:
            if isinstance(self.random, bool) or not isinstance(self.random, int) or self.random < 1:
                raise InputError("--random", "N", self.random, "a whole number of runs >= 1")
            if isinstance(self.seed, bool) or not isinstance(self.seed, int) or not 0 <= self.seed < SEED_LIMIT:
                raise InputError(
                    f"--random {self.random}",
                    "--seed",
                    self.seed if not isinstance(self.seed, int) or self.seed < 10**40 else "a huge number",
                    "a whole number from 0 to 2^128 - 1 (random sweeps need --seed S to be reproducible)",
                )
        elif self.seed is not None:
            raise InputError("--seed", "S", self.seed, "--seed only together with --random N")
        if (
            isinstance(self.max_runs, bool)
            or not isinstance(self.max_runs, int)
            or not 1 <= self.max_runs <= MAX_RUNS_LIMIT
        ):
            shown = self.max_runs if not isinstance(self.max_runs, int) or self.max_runs < 10**40 else "a huge number"
            raise InputError("--max-runs", "N", shown, f"a whole number from 1 to {MAX_RUNS_LIMIT}")
        if self.total > self.max_runs:
            if self.random is not None:
                what = f"--random {self.random}"
            else:
                what = " x ".join(str(p.count) for p in self.params) + f" = {self.total} runs"
            raise InputError(
                "uneven sweep",
                "--max-runs",
                self.total,
                f"at most {self.max_runs} runs per sweep (this sweep has {what}); raise the bound with --max-runs N",
            )

    @property
    def total(self) -> int:
        """Number of runs."""
        if self.random is not None:
            return self.random
        return math.prod(p.count or 1 for p in self.params)

    @staticmethod
    def from_options(
        scenario: str,
        params: list[str],
        overrides: list[str] | None = None,
        random: int | None = None,
        seed: int | None = None,
        max_runs: int | None = None,
    ) -> SweepSpec:
        """Build a spec from command-line strings (``--param`` texts, ``--set`` texts)."""
        ref = (
            str(Path(scenario).resolve()) if (Path(scenario).suffix == ".toml" or Path(scenario).exists()) else scenario
        )
        parsed = tuple(parse_param(text, random is not None) for text in params)
        return SweepSpec(ref, parsed, tuple(overrides or ()), random, seed, MAX_RUNS if max_runs is None else max_runs)

    @property
    def kind(self) -> str:
        """``grid`` or ``random``."""
        return "grid" if self.random is None else "random"

    @property
    def columns(self) -> list[str]:
        """Parameter column names, in ``--param`` order."""
        return [p.column for p in self.params]

    def values(self) -> np.ndarray:
        """Swept values, one row per run in run-index order [unit of each key] (runs, params)."""
        if self.random is None:
            axes = [np.linspace(p.start, p.stop, p.count) for p in self.params]
            return np.array(list(itertools.product(*axes)), dtype=float).reshape(-1, len(self.params))
        rng = np.random.default_rng(self.seed)
        low = np.array([p.start for p in self.params])
        high = np.array([p.stop for p in self.params])
        return rng.uniform(low, high, size=(self.random, len(self.params)))

    def as_dict(self) -> dict[str, Any]:
        """JSON form recorded in ``sweep.json`` (and compared on ``--resume``)."""
        sampling: dict[str, Any] = {"kind": self.kind}
        if self.random is not None:
            sampling.update(n=self.random, seed=self.seed)
        return {
            "scenario": self.scenario,
            "params": [p.text for p in self.params],
            "set": list(self.overrides),
            "sampling": sampling,
        }

    def command(self, out: Path, subcommand: str = "sweep") -> list[str]:
        """The ``uneven sweep`` (or ``subcommand``) arguments that reproduce this sweep into ``out``."""
        argv = ["uneven", subcommand, self.scenario]
        for p in self.params:
            argv += ["--param", p.text]
        if self.random is not None:
            argv += ["--random", str(self.random), "--seed", str(self.seed)]
        for o in self.overrides:
            argv += ["--set", o]
        return argv + ["--out", str(out)]


@dataclass(frozen=True)
class Plan:
    """A validated sweep: the base scenario and every run.

    Attributes:
        spec: the sweep.
        base: the scenario with the fixed overrides only.
        tasks: one per run, in run-index order.
    """

    spec: SweepSpec
    base: Scenario
    tasks: list[Task]


def plan(spec: SweepSpec) -> Plan:
    """Expand every point of a sweep and validate them (every point, or a representative set; no run yet).

    Raises:
        InputError: a bad key or value; names the ``--param`` (or ``--set``) it came from.
        UnknownNameError: the scenario does not exist.
    """
    base = load_scenario(spec.scenario, list(spec.overrides))
    values = spec.values()
    tasks = []
    for index, row in enumerate(values):
        own = point_overrides(spec.params, [float(v) for v in row], base.resolved)
        overrides = (*spec.overrides, *(text for _, text in own))
        values_by_column = {p.column: float(v) for p, v in zip(spec.params, row, strict=True)}
        tasks.append(Task(index, spec.scenario, overrides, values_by_column, len(spec.overrides)))
    checked = range(len(tasks)) if len(tasks) <= FULL_VALIDATION else representative(spec, values)
    for index in checked:
        _validate(spec, base, values[index])
    return Plan(spec, base, tasks)


def representative(spec: SweepSpec, values: np.ndarray) -> list[int]:
    """Run indices to validate in a large sweep: the corners, each parameter's values, first and last.

    Args:
        spec: the sweep.
        values: its points (runs, params).
    """
    n = len(values)
    picked = {0, n - 1}
    if spec.random is not None:
        picked.update(range(min(n, FULL_VALIDATION)))
        return sorted(picked)
    counts = [p.count or 1 for p in spec.params]
    strides = [math.prod(counts[j + 1 :]) for j in range(len(counts))]  # row-major, last fastest
    for j, c in enumerate(counts):  # each parameter alone, the others at their first value
        for i in np.unique(np.linspace(0, c - 1, min(c, VALUES_PER_PARAM)).round().astype(int)):
            picked.add(int(i) * strides[j])
    if len(counts) <= MAX_CORNER_PARAMS:
        for corner in itertools.product(*[(0, c - 1) for c in counts]):
            picked.add(sum(i * st for i, st in zip(corner, strides, strict=True)))
    return sorted(picked)


def _validate(spec: SweepSpec, base: Scenario, row: np.ndarray) -> None:
    own = point_overrides(spec.params, [float(v) for v in row], base.resolved)
    try:  # the same as load_scenario(spec.scenario, [*spec.overrides, *own]), without reading the file again
        with_overrides(base, [text for _, text in own], "uneven sweep")
    except InputError as exc:
        for p, text in own:
            if exc.source == f"--set {text}":
                raise InputError(p.source, exc.key, exc.value, exc.expected) from None
        raise
