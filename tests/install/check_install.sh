#!/usr/bin/env bash
# The installed package, as another project uses it: `cmake --install` to a fresh prefix, then
# (from copies outside saa's tree, so that nothing can reach into it) build the example avoider
# plugin with find_package(saa) alone, run `saa check-avoider` and a campaign on it with the
# installed saa, and build and run a program that links the installed libraries.
# Usage: check_install.sh BUILD_DIR SOURCE_DIR   (works in a temporary directory, removed on success)
set -euo pipefail
build=$1 src=$2
work=$(mktemp -d "${TMPDIR:-/tmp}/saa-install-check.XXXXXX")
prefix=$work/prefix
fail() { echo "check_install: $*" >&2; exit 1; }

cmake --install "$build" --prefix "$prefix" > "$work/install.log"
for f in bin/saa include/saa/avoiders/plugin.h include/saa/avoiders/avoider.h include/saa/engine/avoidance.h \
         include/saa/engine/version.h lib/libsaa_engine.a lib/libsaa_avoiders.a lib/libsaa_sampler.a lib/libsaa_runner.a lib/libsaa_reports.a \
         lib/cmake/saa/saaConfig.cmake lib/cmake/saa/saaConfigVersion.cmake lib/cmake/saa/saaTargets.cmake \
         lib/cmake/saa/saaPlugin.cmake; do
  [ -e "$prefix/$f" ] || fail "missing $f"
done
# Only the headers a user needs: not the built-in avoiders' own, not the tests'.
[ ! -e "$prefix/include/saa/avoiders/guidance.h" ] || fail "installs avoiders/guidance.h, an implementation header"
[ -z "$(find "$prefix" -name '*.cc')" ] || fail "installs sources"

# The example plugin, from a copy, against the prefix alone.
cp -r "$src/examples/avoider_plugin" "$work/plugin_src"
cmake -S "$work/plugin_src" -B "$work/plugin_build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH="$prefix" \
  > "$work/plugin_configure.log"
cmake --build "$work/plugin_build" > "$work/plugin_build.log"
! grep -q -- "$src" "$work/plugin_build/build.ninja" "$work/plugin_build/CMakeCache.txt" ||
  fail "the plugin's build refers into saa's source tree ($src)"
plugin=$work/plugin_build/libbrake_and_turn.so
[ -f "$plugin" ] || fail "no $plugin"

"$prefix/bin/saa" check-avoider brake_and_turn --plugin "$plugin" | tee "$work/check.txt"
grep -q "brake_and_turn passes all 10 properties" "$work/check.txt" || fail "check-avoider did not pass"
"$prefix/bin/saa" campaign --plugin "$plugin" --avoiders none,guidance,brake_and_turn --encounters 16 \
  --out "$work/report.json" > "$work/campaign.txt"
/usr/bin/python3 - "$work/report.json" "$plugin" <<'PY'
import json, sys, hashlib, os
r = json.load(open(sys.argv[1]))
assert list(r["avoiders"]) == ["none", "guidance", "brake_and_turn"], list(r["avoiders"])
assert r["avoiders"]["brake_and_turn"]["runs"] == 16
assert "resolved_collisions" in r["avoiders"]["brake_and_turn"], "not paired with none"
[p] = r["plugins"]
assert p["name"] == "brake_and_turn" and p["avoiders"] == ["brake_and_turn"], p
assert p["path"] == os.path.realpath(sys.argv[2]), p
assert p["sha256"] == hashlib.sha256(open(sys.argv[2], "rb").read()).hexdigest(), p
PY

# A program linking the installed libraries; it also includes every installed header.
cp -r "$src/tests/install/consumer" "$work/consumer_src"
(cd "$prefix/include/saa" && find . -name '*.h' | sort | sed 's|^\./|#include <|; s|$|>|') > "$work/consumer_src/all_headers.cc"
cmake -S "$work/consumer_src" -B "$work/consumer_build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH="$prefix" \
  > "$work/consumer_configure.log"
cmake --build "$work/consumer_build" > "$work/consumer_build.log"
! grep -q -- "$src" "$work/consumer_build/build.ninja" "$work/consumer_build/CMakeCache.txt" || fail "the consumer's build refers into saa's source tree"
"$work/consumer_build/consumer" | tee "$work/consumer.txt"
grep -q "^collision 0 " "$work/consumer.txt" || fail "the consumer's guidance flight collided"
rm -rf "$work"
echo "check_install: ok"
