"""A run that reaches a non-physical state ends the command with one line and exit 2."""

from __future__ import annotations

import dsbp_env
from agents.cli import EXIT_BAD_INPUT, run_command


def test_non_physical_state_is_reported_as_bad_input_by_the_cli(capsys) -> None:
    def diverge(args):
        env = dsbp_env.parallel_env("intersection")
        env.reset(seed=0)
        env.world.states[0, 3] = 1e3
        env.step({})

    args = type("Args", (), {"command": "simulate", "func": staticmethod(diverge)})()
    assert run_command(args) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "non-physical state" in err and err.count("\n") == 1
