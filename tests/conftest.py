"""Shared test fixtures (owned by the USD delivery work; others may add fixtures here).

Importing runner_usd.usd first registers the RunnerGeneAPI schema plugin before any stage exists.
"""

from __future__ import annotations

import importlib
from pathlib import Path

import pytest

import runner_usd.usd  # noqa: F401  registers the schema plugin before pxr builds its registry

DATA = Path(__file__).parent / "data"


def benchmark_script(name: str):
    """tests/benchmarks/NAME.py loaded as a module (the scripts are not a package)."""
    import importlib.util

    path = Path(__file__).parent / "benchmarks" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="session")
def motion():
    """One looped cycle of the synthetic runner (tests/usd_fixtures.py), 19 frames at 24 fps."""
    from usd_fixtures import synthetic_motion

    return synthetic_motion(cycles=1)


@pytest.fixture(scope="session")
def motion2():
    """Two looped cycles of the synthetic runner, 37 frames at 24 fps."""
    from usd_fixtures import synthetic_motion

    return synthetic_motion(cycles=2)


def run_cli(name: str, argv: list[str]) -> int:
    """Run one ``runner-usd`` subcommand through the real dispatcher (error lines, exit codes).

    Builds the parser of that subcommand only, so a test does not depend on other subcommands.
    """
    from runner_usd import cli

    mod = importlib.import_module(f"runner_usd.cli.{cli.COMMANDS[name]}")
    p = cli.Parser(prog=f"runner-usd {name}")
    cli.add_common(p)
    mod.add_arguments(p)
    p.set_defaults(_run=mod.run, command=name)
    return cli.dispatch(p.parse_args(argv))


@pytest.fixture
def cli_run():
    """``cli_run(name, argv) -> exit code`` (see :func:`run_cli`)."""
    return run_cli


@pytest.fixture
def model(request):
    """Run the test under the model its parameter names (``indirect=True``; default: the
    natural model), restoring the previous one after it (runner_usd.variant)."""
    from runner_usd import variant

    with variant.using(getattr(request, "param", variant.NATURAL)) as name:
        yield name


@pytest.fixture
def paper_model():
    """Run the test under the paper's model as printed (a fixed flat foot, eq 7's blends)."""
    from runner_usd import variant

    with variant.using(variant.PAPER) as name:
        yield name
