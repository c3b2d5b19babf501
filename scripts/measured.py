"""Measured blocks in the docs: one dated table per current figure, rewritten by the script
that measures it.

A block is

    <!-- measured: NAME; regenerate: COMMAND -->
    Measured DATE on MACHINE, commit COMMIT, ...

    | the table |
    <!-- /measured -->

tests/docs/check_figures.py checks that every block names its date, machine, commit and the
script that regenerates it, and that no page quotes a measured figure outside a block unless it
is a dated past measurement.
"""

import datetime
import os
import re
import subprocess

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def cpu():
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return "unknown CPU"


def memory_gib():
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemTotal:"):
                    return round(int(line.split()[1]) / 1024 / 1024)
    except OSError:
        pass
    return 0


def debian():
    try:
        with open("/etc/debian_version") as f:
            return "Debian " + f.read().strip()
    except OSError:
        return "Linux"


_commit = None


def commit():
    """The short commit measured, with -dirty when the tree had uncommitted changes when first
    asked (a script asks before it writes its first block, so its own writes do not count)."""
    global _commit
    if _commit is None:
        _commit = _read_commit()
    return _commit


def _read_commit():
    head = subprocess.run(["git", "-C", ROOT, "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                          check=True).stdout.strip()
    dirty = subprocess.run(["git", "-C", ROOT, "status", "--porcelain", "--untracked-files=no"], capture_output=True,
                           text=True, check=True).stdout.strip()
    return head + ("-dirty" if dirty else "")


def machine():
    """The machine as the docs name it: processor, cores, memory, system."""
    return f"{os.cpu_count()}-core {cpu()} ({memory_gib()} GiB, {debian()})"


def header(extra=""):
    line = f"Measured {datetime.date.today().isoformat()} on a {machine()}, commit {commit()}"
    return line + (f", {extra}" if extra else "") + "."


def replace_block(path, name, body):
    """Replaces the body of block NAME in the page at PATH (relative to the repository)."""
    full = os.path.join(ROOT, path)
    with open(full, encoding="utf-8") as f:
        text = f.read()
    pattern = re.compile(r"(<!-- measured: " + re.escape(name) + r";[^>]*-->\n)(.*?)(<!-- /measured -->)", re.S)
    if not pattern.search(text):
        raise SystemExit(f"{path}: no measured block named {name}")
    text = pattern.sub(lambda m: m.group(1) + body.rstrip("\n") + "\n" + m.group(3), text, count=1)
    tmp = full + ".tmp"
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(text)
    os.replace(tmp, full)
