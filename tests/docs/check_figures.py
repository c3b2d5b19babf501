#!/usr/bin/env python3
"""Fails when the docs quote a measured figure that has no single, dated source.

usage: check_figures.py REPO | --self-test

A measured figure is a number with a unit of cost: ns, µs, MB, encounter-runs/s, enc/s, a
multiple of real time, or a speed-up (2.4×). Every current figure lives in a measured block
(scripts/measured.py), which must name its date, machine, commit and the script that
regenerates it. Outside the blocks, a page may quote a measured figure only as a past
measurement, in a paragraph that gives its date or below such a paragraph in the same section;
and no page repeats a
figure that a block holds. Program output in code fences is what a command printed, and
docs/performance-history.md is the dated history: both are left alone.
"""

import glob
import os
import re
import sys



def self_test():
    """The checker on pages that break each rule, and on one that keeps them: it must tell them apart."""
    import subprocess
    import tempfile
    block = ("<!-- measured: t; regenerate: scripts/m -->\nMeasured 2026-01-02 on a 2-core CPU (1 GiB, Debian 12), "
             "commit abcdef0.\n\n| a | 2.5 µs |\n<!-- /measured -->\n")
    cases = {
        "kept": ("", "Intro.\n\nOn 2026-01-01 it took 9.1 µs.\n\n- and 3.2 µs\n", 0),
        "undated": ("", "It takes 9.1 µs.\n", 1),
        "repeated": ("", "It takes 2.5 µs, as measured.\n", 1),
        "dirty": ("-dirty", "Nothing.\n", 1),
        "a target is no figure": ("", "The target is ≤ 10 µs, and 2 × 3 is arithmetic.\n", 0),
    }
    for name, (dirty, readme, want) in cases.items():
        with tempfile.TemporaryDirectory() as d:
            os.makedirs(os.path.join(d, "docs")), os.makedirs(os.path.join(d, "scripts"))
            open(os.path.join(d, "scripts", "m"), "w").close()
            with open(os.path.join(d, "README.md"), "w") as f:
                f.write(readme)
            with open(os.path.join(d, "docs", "p.md"), "w") as f:
                f.write(block.replace("abcdef0", "abcdef0" + dirty))
            got = subprocess.run([sys.executable, __file__, d], capture_output=True, text=True).returncode
            if got != want:
                sys.exit(f"self-test {name}: exit {got}, expected {want}")
    print("check_figures self-test: every rule caught")
    sys.exit(0)


if sys.argv[1] == "--self-test":
    self_test()
root = sys.argv[1]
pages = [os.path.join(root, "README.md")] + sorted(glob.glob(os.path.join(root, "docs", "*.md")))
exempt = {os.path.join(root, "docs", "performance-history.md")}

number = r"(?:\d{1,3}(?:[  ]\d{3})+|\d+)(?:[.,]\d+)?"  # 1 000 or 1000, 2.5
# A bound (≤ 2 µs, at least 1 000×) is a target or a limit, not a measurement; a product
# (2 × 3) is arithmetic: a speed-up's × follows its number directly.
figure = re.compile(r"(?<![≤≥<>]\s)(?<![\w.≤≥<>])(" + number + r"(?:\s?[–-]\s?" + number + r")?)"
                    r"(\s?(?:ns|µs|MB|encounter-runs/s|enc/s|[×x] real time)|×)(?![\w(])")
date = re.compile(r"\b20\d\d-[01]\d-[0-3]\d\b")
block = re.compile(r"<!-- measured: ([\w-]+); regenerate: ([^>]*?) -->\n(.*?)<!-- /measured -->", re.S)
header = re.compile(r"^Measured (20\d\d-[01]\d-[0-3]\d) on an? (.+?), commit ([0-9a-f]{7,40})\b(-dirty)?")

failures = []
held = {}  # figure text -> the block that holds it


def figures(text):
    return [m.group(0).replace(" ", " ") for m in figure.finditer(text)]


def strip_fences(text):
    return re.sub(r"```.*?```", lambda m: "\n" * m.group(0).count("\n"), text, flags=re.S)


texts = {}
for page in pages:
    with open(page, encoding="utf-8") as f:
        texts[page] = f.read()

names = set()
for page, text in texts.items():
    rel = os.path.relpath(page, root)
    for m in block.finditer(text):
        name, regenerate, body = m.groups()
        where = f"{rel}: measured block {name}"
        if name in names:
            failures.append(f"{where}: a second block of that name")
        names.add(name)
        script = regenerate.split()[0] if regenerate.split() else ""
        if not os.path.isfile(os.path.join(root, script)):
            failures.append(f"{where}: 'regenerate: {regenerate}' names no script of the repository")
        h = header.match(body.strip())
        if not h:
            failures.append(f"{where}: does not begin 'Measured DATE on MACHINE, commit COMMIT' (never measured?)")
        elif h.group(4):
            failures.append(f"{where}: measured on an uncommitted tree ({h.group(3)}-dirty): commit, then measure")
        if "|" not in body:
            failures.append(f"{where}: holds no table")
        for fig in figures(body):
            held.setdefault(fig, f"{rel} ({name})")

for page, text in texts.items():
    if page in exempt:
        continue
    rel = os.path.relpath(page, root)
    outside = block.sub(lambda m: "\n" * m.group(0).count("\n"), strip_fences(text))
    # Paragraphs: split at blank lines and headings. A date dates its paragraph and the tables and
    # lists right after it (a "Measured" section says its date once, above its table and notes).
    dated_before = False
    for m in re.finditer(r"\S.*?(?=\n[ \t]*\n|\n#|\Z)", outside, re.S):
        para = m.group(0)
        line_no = outside.count("\n", 0, m.start()) + 1
        follows = re.match(r"(\||- |\d+\. )", para) is not None  # a table or a list
        dated = bool(date.search(para)) or (follows and dated_before)
        for fig in figures(para):
            if fig in held:
                failures.append(f"{rel}:{line_no}: '{fig}' repeats a figure of {held[fig]}: link to it instead")
            elif not dated:
                failures.append(f"{rel}:{line_no}: '{fig}' is a measured figure with no date and no measured block")
        dated_before = dated

if failures:
    print("\n".join(failures))
    sys.exit(1)
print(f"figures: {len(names)} measured blocks, {len(held)} figures in them; no undated or repeated figure "
      f"in {len(pages) - len(exempt)} pages")
