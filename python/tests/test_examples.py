"""The scripts of python/examples run to completion."""

import pathlib
import runpy
import sys

import pytest

EXAMPLES = pathlib.Path(__file__).resolve().parents[1] / "examples"


def run_example(name, argv, monkeypatch):
    monkeypatch.setattr(sys, "argv", [name, *argv])
    runpy.run_path(str(EXAMPLES / name), run_name="__main__")


def test_traci_loop(monkeypatch, capsys):
    run_example("traci_loop.py", [], monkeypatch)
    out = capsys.readouterr().out
    # after the last instruction the platoon holds 90 km/h
    last = [line for line in out.splitlines() if line.strip().startswith("70.0")][0]
    speeds = [float(x) for x in last.split()[1:5]]
    assert all(abs(v - 90.0) < 0.05 for v in speeds), last


def test_pd_controller(monkeypatch, capsys):
    run_example("pd_controller.py", [], monkeypatch)
    assert "V2 = Python PD:" in capsys.readouterr().out


def test_braking_study_figure(monkeypatch, tmp_path, capsys):
    pytest.importorskip("matplotlib")
    run_example("braking_study.py", ["--out", str(tmp_path)], monkeypatch)
    figure = tmp_path / "braking_study.png"
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "27 configurations" in capsys.readouterr().out


def test_the_docstring_examples():
    import doctest

    import mixplat

    failures, tried = doctest.testmod(
        mixplat, extraglobs={"mixplat": mixplat}, optionflags=doctest.ELLIPSIS
    )
    assert tried >= 8 and failures == 0
