"""Results for a report: help on every option, exports that round-trip, labels, pictures checked by their content."""

import csv
import json

import click
import numpy as np
import pytest
import typer
from typer.testing import CliRunner

import triaxlab
from triaxlab.cli import app

runner = CliRunner()
GOOD = "triaxlab: 1\nmaterial: miho\ninitial: {cell_pressure: 50 kPa}\nstages:\n"


def test_every_option_has_help_and_there_is_a_version():
    missing = []

    def walk(cmd, path):
        for p in cmd.params:
            if isinstance(p, click.Option) and not p.help:
                missing.append((path, p.opts))
        if isinstance(cmd, click.Group):
            for name, sub in cmd.commands.items():
                walk(sub, path + " " + name)

    walk(typer.main.get_command(app), "triaxlab")
    assert missing == []
    res = runner.invoke(app, ["--version"])
    assert res.exit_code == 0 and res.output.strip() == f"triaxlab {triaxlab.__version__}"
