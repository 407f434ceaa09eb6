"""The drystack command line, for tests that compare with it."""

import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


def binary() -> str:
    path = os.environ.get("DRYSTACK_BIN", str(ROOT / "target" / "debug" / "drystack"))
    if not pathlib.Path(path).exists():
        pytest.fail(f"{path} not found: build it first (cargo build), or set DRYSTACK_BIN")
    return path


def run(*args: str) -> str:
    """stdout of ``drystack ARGS``, which must succeed."""
    return subprocess.run([binary(), *args], check=True, capture_output=True, text=True).stdout
