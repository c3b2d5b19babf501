"""The second process of check_avoider's `deterministic` property: reads lists of calls (JSON)
on stdin, feeds each to a fresh instance of the avoider, and writes every call's output bits
(JSON) on stdout, as `saa check-avoider --feed` does for the saa command.

Usage: python3 -m saa._feed NAME [--class MODULE:QUALNAME] [--plugin PATH]...
"""

import argparse
import importlib
import sys

import saa


def main():
    parser = argparse.ArgumentParser(prog="python3 -m saa._feed")
    parser.add_argument("name")
    parser.add_argument("--class", dest="cls", default=None)
    parser.add_argument("--plugin", action="append", default=[])
    a = parser.parse_args()
    for path in a.plugin:
        saa.load_plugin(path)
    if a.cls:
        module, qualname = a.cls.split(":", 1)
        obj = importlib.import_module(module)
        for part in qualname.split("."):
            obj = getattr(obj, part)
        if a.name not in saa.avoiders():  # importing it may have registered it already
            saa.register_avoider(obj)
    sys.stdout.write(saa._saa.outputs_of(a.name, sys.stdin.read()))


if __name__ == "__main__":
    main()
