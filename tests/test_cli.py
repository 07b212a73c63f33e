"""The ``semantic-mpc`` entry point: --version, doctor, error reporting, bench dispatch."""

from __future__ import annotations

import argparse
import importlib.metadata
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from semantic_mpc import cli
from semantic_mpc._version import __version__
from semantic_mpc.doctor import CORE_DEPENDENCIES, run_checks
from tests.conftest import require

EXE = Path(sys.executable).with_name("semantic-mpc")


def test_version(capsys) -> None:
    with pytest.raises(SystemExit) as info:
        cli.main(["--version"])
    assert info.value.code == 0
    assert capsys.readouterr().out.strip() == f"semantic-mpc {__version__}"


def test_no_command_prints_help(capsys) -> None:
    assert cli.main([]) == 2
    assert "usage: semantic-mpc" in capsys.readouterr().out


def test_doctor_json_entry_point_lists_versions() -> None:
    require(EXE.exists(), "semantic-mpc script not installed in this venv (run 'make install')")
    proc = subprocess.run([str(EXE), "doctor", "--json"], capture_output=True, text=True,
                          timeout=120)
    report = json.loads(proc.stdout)
    assert proc.returncode == (0 if report["ok"] else 1)
    checks = {c["name"]: c for c in report["checks"]}
    assert checks["python"]["version"] == ".".join(map(str, sys.version_info[:3]))
    for dist in CORE_DEPENDENCIES.values():
        assert checks[dist]["ok"], checks[dist]
        assert checks[dist]["version"] == importlib.metadata.version(dist)
    assert {"influxd", "shared"} <= set(checks)


def test_doctor_fails_naming_missing_influxd(monkeypatch, tmp_path, capsys) -> None:
    monkeypatch.setenv("PATH", str(tmp_path))  # an empty folder: no influxd on PATH
    monkeypatch.delenv("SEMANTIC_MPC_INFLUXD", raising=False)
    report = run_checks()
    influxd = next(c for c in report["checks"] if c["name"] == "influxd")
    assert report["ok"] is False and influxd["ok"] is False
    assert "apt-get install influxdb" in influxd["fix"]
    assert cli.main(["doctor"]) == 1
    out = capsys.readouterr().out
    assert "MISS influxd" in out and "apt-get install influxdb" in out
    assert out.rstrip().endswith("some checks failed")
    assert cli.main(["doctor", "--json"]) == 1
    assert json.loads(capsys.readouterr().out)["ok"] is False


def test_doctor_fails_naming_missing_shared(monkeypatch, tmp_path, capsys) -> None:
    import semantic_mpc._shared as shared_mod

    monkeypatch.setenv("SEMANTIC_MPC_SHARED", str(tmp_path / "nowhere"))
    monkeypatch.setattr(shared_mod, "_PROJECT_ROOT", tmp_path / "a" / "b")
    monkeypatch.chdir(tmp_path)
    assert cli.main(["doctor"]) == 1
    out = capsys.readouterr().out
    assert "MISS shared" in out and "SEMANTIC_MPC_SHARED" in out


def test_doctor_fails_naming_a_broken_dependency(monkeypatch, capsys) -> None:
    from semantic_mpc import doctor

    monkeypatch.setitem(doctor.CORE_DEPENDENCIES, "no_such_module_xyz", "no-such-dist")
    assert cli.main(["doctor"]) == 1
    out = capsys.readouterr().out
    assert "MISS no-such-dist" in out and "make install" in out


def test_library_errors_are_one_line_exit_1(capsys) -> None:
    assert cli.main(["ts", "ids", "--store", "nosuch:x"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("semantic-mpc: error: url: unsupported time-series store URL")
    assert err.count("\n") == 1 and "Traceback" not in err


def test_bench_dispatch_prints_json(monkeypatch, capsys) -> None:
    monkeypatch.setitem(cli.BENCHMARKS, "timeseries", "platform:python_version")
    assert cli.main(["bench", "timeseries", "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == ".".join(map(str, sys.version_info[:3]))


def test_bench_rejects_unknown_name(capsys) -> None:
    with pytest.raises(SystemExit) as info:
        cli.main(["bench", "nope"])
    assert info.value.code == 2
    assert "invalid choice: 'nope'" in capsys.readouterr().err


def test_python_m_entry_point() -> None:
    proc = subprocess.run([sys.executable, "-m", "semantic_mpc.cli", "--version"],
                          capture_output=True, text=True, timeout=60,
                          env={**os.environ, "PYTHONWARNINGS": "error::DeprecationWarning"})
    assert proc.returncode == 0 and proc.stdout.strip() == f"semantic-mpc {__version__}"


def _sub_names(parser: argparse.ArgumentParser) -> dict[str, set[str]]:
    """Top-level command -> its sub-commands (empty for a leaf)."""
    def group(p: argparse.ArgumentParser) -> Any:
        return next((a for a in p._actions if isinstance(a, argparse._SubParsersAction)), None)

    out = {}
    for name, p in group(parser).choices.items():
        g = group(p)
        out[name] = set(g.choices) if g is not None else set()
    return out


def test_the_command_table_matches_what_the_modules_register():
    from semantic_mpc.cli import _COMMANDS, build_parser

    full = _sub_names(build_parser())
    assert set(full) == set(_COMMANDS)
    for command in _COMMANDS:  # the modules of one command give it all its sub-commands
        assert _sub_names(build_parser(command))[command] == full[command], command
