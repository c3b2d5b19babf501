#!/usr/bin/python3
"""Fails when a relative link in README.md, CHANGELOG.md or docs/*.md names a file that does not
exist. Usage: check_links.py SOURCE_DIR"""
import glob
import os
import re
import sys

root = sys.argv[1]
pages = [os.path.join(root, p) for p in ("README.md", "CHANGELOG.md")] + glob.glob(os.path.join(root, "docs", "*.md"))
broken = []
links = 0
for page in pages:
    with open(page) as f:
        text = f.read()
    for m in re.finditer(r"\]\(([^)#\s]+)(#[^)]*)?\)", text):
        target = m.group(1)
        if re.match(r"^[a-z]+:", target):
            continue  # an absolute URL
        links += 1
        if not os.path.exists(os.path.normpath(os.path.join(os.path.dirname(page), target))):
            broken.append(f"{os.path.relpath(page, root)}: {target}")
for b in broken:
    print("broken link:", b)
print(f"links: {links} relative links in {len(pages)} pages, {len(broken)} broken")
sys.exit(1 if broken else 0)
