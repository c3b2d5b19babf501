"""Fixtures of the Python package's tests: the saa executable the results are held against, and
a temporary directory of this build's own. ctest sets the environment (tests/CMakeLists.txt)."""

import json
import os
import subprocess

import pytest


@pytest.fixture(scope="session")
def saa_binary():
    return os.environ["SAA_BINARY"]


@pytest.fixture(scope="session")
def plugin_dir():
    return os.environ["SAA_PLUGIN_DIR"]


@pytest.fixture
def tmp(tmp_path):
    return tmp_path


def run_cli(binary, *args, check=True):
    r = subprocess.run([binary, *map(str, args)], capture_output=True, text=True)
    if check and r.returncode != 0:
        raise AssertionError(f"saa {' '.join(map(str, args))}: exit {r.returncode}\n{r.stderr}")
    return r


def read_json(path):
    with open(path) as f:
        return json.load(f)


def read_lines(path):
    with open(path) as f:
        return [json.loads(line) for line in f]
