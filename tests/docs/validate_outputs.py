#!/usr/bin/python3
"""Validates saa's documents against docs/schemas/*.schema.json with Debian's python3-jsonschema
(draft 2020-12), and checks that the schemas reject broken documents.

Usage: validate_outputs.py SAA_BINARY SOURCE_DIR WORK_DIR PLUGIN
Fresh outputs are written by the binary into WORK_DIR: a campaign report, its records and
journal, a replay summary, `saa defaults` and a sampled encounter; every shipped config is
checked too, and a campaign and check-avoider verdicts with the avoider plugin PLUGIN (the
example's brake_and_turn). Exit 0 when every check holds; each failure is printed.
"""
import copy
import glob
import json
import os
import subprocess
import sys

import jsonschema

saa, source, work, plugin = sys.argv[1:5]
os.makedirs(work, exist_ok=True)
failures = []


def schema(name):
    with open(os.path.join(source, "docs", "schemas", name + ".schema.json")) as f:
        s = json.load(f)
    jsonschema.Draft202012Validator.check_schema(s)
    return jsonschema.Draft202012Validator(s)


def check(validator, doc, what):
    errors = sorted(validator.iter_errors(doc), key=lambda e: list(e.path))
    for e in errors[:5]:
        failures.append(f"{what}: {'/'.join(map(str, e.path))}: {e.message[:200]}")
    return not errors


def reject(validator, doc, what):
    if validator.is_valid(doc):
        failures.append(f"broken document accepted: {what}")


def broken(doc, edit):
    d = copy.deepcopy(doc)
    edit(d)
    return d

def run(*args):
    r = subprocess.run([saa, *args], capture_output=True, text=True)
    if r.returncode != 0:
        failures.append(f"saa {' '.join(args)} exited {r.returncode}: {r.stderr[-500:]}")
    return r.stdout


def load_lines(path):
    with open(path) as f:
        return [json.loads(line) for line in f if line.strip()]


config, report, record, replay, journal, estimate, falsify, check_avoider, avoider_case, sweep = (
    schema(n) for n in ("config", "report", "record", "replay", "journal", "estimate", "falsify", "check_avoider", "avoider_case",
                        "sweep"))

# Configs: the defaults, every shipped config, a sampled encounter.
defaults = json.loads(run("defaults"))
check(config, defaults, "saa defaults")
for path in sorted(glob.glob(os.path.join(source, "configs", "*.json"))):
    with open(path) as f:
        check(config, json.load(f), path)
check(config, json.loads(run("sample", "--encounter", "7")), "saa sample --encounter 7")

# Outputs, written now.
rep, rec, jou, sim = (os.path.join(work, n) for n in ("report.json", "records.jsonl", "journal.jsonl", "replay.json"))
for p in (jou,):
    if os.path.exists(p):
        os.remove(p)
run("campaign", "--encounters", "6", "--avoiders", "none,guidance,vo,brake_and_turn", "--perception", "ground_truth",
    "--out", rep, "--records", rec, "--journal", jou, "--threads", "2", "--plugin", plugin)
checks = {}
for name, extra in (("guidance", []), ("brake_and_turn", ["--plugin", plugin])):
    out = os.path.join(work, f"check_{name}.json")
    run("check-avoider", name, "--json", out, *extra)
    with open(out) as f:
        checks[name] = json.load(f)
    check(check_avoider, checks[name], f"check-avoider {name}")
# A failing check (the pilot alone breaks bounded): its verdicts name the counterexample, which
# has its own schema and replays.
cases = os.path.join(work, "cases")
out = os.path.join(work, "check_none.json")
r = subprocess.run([saa, "check-avoider", "none", "--cases", "200", "--case-dir", cases, "--json", out], capture_output=True, text=True)
if r.returncode != 1:
    failures.append(f"saa check-avoider none exited {r.returncode}, not 1: {r.stderr[-500:]}")
with open(out) as f:
    failed_check = json.load(f)
check(check_avoider, failed_check, "check-avoider none")
counterexamples = [p["counterexample"] for p in failed_check["properties"] if p["counterexample"]]
if not counterexamples:
    failures.append("check-avoider none wrote no counterexample")
for path in counterexamples:
    with open(path) as f:
        case_doc = json.load(f)
    check(avoider_case, case_doc, path)
    reject(avoider_case, broken(case_doc, lambda d: d.pop("inputs")), "a bounded counterexample without inputs")
    reject(avoider_case, broken(case_doc, lambda d: d["inputs"][0].update(r_max_mps=0)), "a counterexample with r_max 0")
reject(check_avoider, broken(failed_check, lambda d: d["properties"][2].update(counterexample="")), "an empty counterexample path")
run("replay", os.path.join(source, "configs", "paper_two_objects.json"), "--avoider", "guidance", "--json", sim)
with open(rep) as f:
    report_doc = json.load(f)
check(report, report_doc, "campaign report")
# Its config names a plugin avoider: the schema saa generates with the plugin loaded knows it.
config_with_plugin = jsonschema.Draft202012Validator(json.loads(run("defaults", "--schema", "--plugin", plugin)))
check(config_with_plugin, report_doc["config"], "campaign report: config")
reject(config, report_doc["config"], "a config naming a plugin avoider, against the schema without the plugin")
# A shard's partial report, and the two shards merged.
shards = [os.path.join(work, f"shard{i}.json") for i in range(2)]
for i, path in enumerate(shards):
    run("campaign", "--encounters", "6", "--avoiders", "none,guidance", "--perception", "ground_truth", "--shard", f"{i}/2",
        "--out", path)
merged = os.path.join(work, "merged.json")
run("merge", *shards, "--out", merged)
for name, path in (("shard 0/2", shards[0]), ("merged shards", merged)):
    with open(path) as f:
        check(report, json.load(f), f"{name} report")
records = load_lines(rec)
if len(records) != 24:
    failures.append(f"records: {len(records)} lines, expected 24")
for i, r in enumerate(records):
    check(record, r, f"records line {i + 1}")
lines = load_lines(jou)
if [p["name"] for p in report_doc["plugins"]] != ["brake_and_turn"] or "plugins" not in lines[0]:
    failures.append("the report and the journal header do not record the plugin")
for i, line in enumerate(lines):
    check(journal, line, f"journal line {i + 1}")
    for r in line.get("records", []):
        check(record, r, f"journal line {i + 1} record")
nominal = os.path.join(source, "configs", "campaign_nominal.json")
estimates = {}
for method, extra in (("mc", ["--max-runs", "40"]), ("ce", ["--ce-samples", "20", "--max-runs", "60"]),
                      ("ams", ["--particles", "10", "--kill", "2", "--moves", "1", "--max-runs", "60"]),
                      ("mixture", ["--mixture-samples", "20", "--max-runs", "80"])):
    out = os.path.join(work, f"estimate_{method}.json")
    run("estimate", nominal, "--avoider", "guidance", "--method", method, "--keep", "2", "--out", out, *extra)
    with open(out) as f:
        estimates[method] = json.load(f)
    check(estimate, estimates[method], f"estimate report ({method})")
    check(config, estimates[method]["model"]["config"], f"estimate report ({method}): model")
    if estimates[method]["aggregate"] is not None:
        # The aggregate is a report's avoider entry: validate it against that definition.
        with open(os.path.join(source, "docs", "schemas", "report.schema.json")) as f:
            avoider_schema = json.load(f)
        avoider_schema = dict(avoider_schema, **{"$ref": "#/$defs/avoider"})
        for key in ("required", "properties", "additionalProperties", "type", "title", "description"):
            avoider_schema.pop(key, None)
        check(jsonschema.Draft202012Validator(avoider_schema), estimates[method]["aggregate"], f"estimate report ({method}): aggregate")
    for i, w in enumerate(estimates[method]["worst"]):
        check(config, w["config"], f"estimate report ({method}): worst {i}")
fal = os.path.join(work, "falsify.json")
run("falsify", nominal, "--differential", "none,guidance", "--budget", "12", "--starts", "2", "--keep", "2", "--out", fal)
with open(fal) as f:
    falsify_doc = json.load(f)
check(falsify, falsify_doc, "falsify report")
check(config, falsify_doc["model"]["config"], "falsify report: model")
for i, w in enumerate(falsify_doc["worst"]):
    check(config, w["config"], f"falsify report: worst {i}")
with open(sim) as f:
    replay_doc = json.load(f)
check(replay, replay_doc, "replay summary")
check(config, replay_doc["config"], "replay summary: config")
check(record, replay_doc["record"], "replay summary: record")

# A sweep and a sweep's shard merged; each point's report is a campaign report.
sweep_file = os.path.join(work, "sweep.json")
with open(sweep_file, "w") as f:
    json.dump({"description": "validate", "sweep": {"avoiders": ["guidance"], "encounters": 4, "axes": [
        {"pointer": "/zones/ttc_threshold_s", "values": [3, 5]},
        {"pointer": "/perception/mode", "values": ["ground_truth"]}]}}, f)
check(config, json.load(open(sweep_file)), "sweep file")
sweep_docs = {}
sweep_journal = os.path.join(work, "sweep.journal")
if os.path.exists(sweep_journal):
    os.remove(sweep_journal)
for name, extra in (("whole", ["--journal", sweep_journal]), ("shard0", ["--shard", "0/2"]), ("shard1", ["--shard", "1/2"])):
    out = os.path.join(work, f"sweep_{name}.json")
    run("sweep", sweep_file, "--out", out, *extra)
    with open(out) as f:
        sweep_docs[name] = json.load(f)
merged_sweep = os.path.join(work, "sweep_merged.json")
run("merge", os.path.join(work, "sweep_shard0.json"), os.path.join(work, "sweep_shard1.json"), "--out", merged_sweep)
with open(merged_sweep) as f:
    sweep_docs["merged"] = json.load(f)
estimate_sweep = os.path.join(work, "sweep_estimate.json")
run("sweep", sweep_file, "--estimate", "mc", "--max-runs", "40", "--relative-error", "0.9", "--out", estimate_sweep)
with open(estimate_sweep) as f:
    sweep_docs["estimate"] = json.load(f)
for name, doc in sweep_docs.items():
    check(sweep, doc, f"sweep report ({name})")
    for p in doc["points"]:
        if p["report"] is not None:
            check(report, p["report"], f"sweep report ({name}): point {p['index']}")
        for a, e in p.get("estimates", {}).items():
            check(estimate, e, f"sweep report ({name}): point {p['index']}: {a}'s estimate")
sweep_lines = load_lines(sweep_journal)
if len(sweep_lines) != 1 + 2 or sweep_lines[0].get("journal") != "saa.sweep":
    failures.append(f"sweep journal: {len(sweep_lines)} lines, expected a saa.sweep header and 2 blocks")
for i, line in enumerate(sweep_lines):
    check(journal, line, f"sweep journal line {i + 1}")
    for r in line.get("records", []):
        check(record, r, f"sweep journal line {i + 1} record")
reject(journal, broken(sweep_lines[1], lambda d: d.update(point=-1)), "sweep journal block of a negative point")
reject(sweep, broken(sweep_docs["whole"], lambda d: d.pop("pareto")), "sweep without its Pareto front")
reject(sweep, broken(sweep_docs["whole"], lambda d: d["points"][0]["metrics"]["guidance"].pop("risk_ratio")),
       "sweep point without its risk ratio")
reject(sweep, broken(sweep_docs["whole"], lambda d: d["sweep"].update(design="random")), "sweep of an unknown design")

# The schemas must reject broken documents.
reject(config, broken(defaults, lambda d: d["sim"].update(dt_s=-1)), "config with a negative step")
reject(config, broken(defaults, lambda d: d["zones"].update(gamma_m=2)), "config with an unknown key")
reject(config, broken(defaults, lambda d: d["perception"].update(mode="radar")), "config with an unknown perception mode")
reject(config, broken(defaults, lambda d: d["scenario"]["objects"][0].update(position_m=[1])), "object with a 1-D position")
reject(config, broken(defaults, lambda d: d["avoider"].update(name="guidnace")), "config naming an unknown avoider")
reject(config, {"campaign": {"avoiders": ["none", "mpcc"]}}, "campaign with an unknown avoider")
reject(config, {"campaign": {"distribution": {"moving_objects": [1]}}}, "campaign range with one end")
reject(report, broken(report_doc, lambda d: d.pop("campaign_hash")), "report without its hash")
reject(report, broken(report_doc, lambda d: d["avoiders"]["none"].update(collisions=-1)), "report with negative collisions")
reject(report, broken(report_doc, lambda d: d.update(schema="saa.replay")), "report claiming another schema")
reject(report, broken(report_doc, lambda d: d["avoiders"]["none"]["sums"].update(min_rd_m=1.0)), "report whose exact sum is no list")
reject(report, broken(report_doc, lambda d: d.update(shard={"index": 0, "count": 2})), "report with a shard lacking its layout")
reject(record, broken(records[0], lambda d: d.update(outcome="crashed")), "record with an unknown outcome")
reject(record, broken(records[0], lambda d: d.pop("min_rd_m")), "record without min_rd_m")
reject(journal, broken(lines[0], lambda d: d.update(block_size=0)), "journal header with block_size 0")
reject(journal, {"block": 1}, "journal block without records")
reject(journal, broken(lines[0], lambda d: d["plugins"][0].update(sha256="abc")), "journal header with a short plugin hash")
reject(report, broken(report_doc, lambda d: d["plugins"][0].pop("path")), "report whose plugin has no path")
reject(check_avoider, broken(checks["guidance"], lambda d: d["properties"][0].update(property="speed")), "check of an unknown property")
reject(replay, broken(replay_doc, lambda d: d["events"][0].update(type="explosion")), "replay with an unknown event type")
reject(replay, broken(replay_doc, lambda d: d.update(perception="sonar")), "replay with an unknown perception")
reject(estimate, broken(estimates["ce"], lambda d: d.update(method="is")), "estimate by an unknown method")
reject(estimate, broken(estimates["ce"], lambda d: d.update(p=1.5)), "estimate with p > 1")
reject(estimate, broken(estimates["mc"], lambda d: d["worst"][0].pop("x")), "estimate whose worst run has no x")
reject(falsify, broken(falsify_doc, lambda d: d.update(method="annealing")), "falsify by an unknown method")
reject(falsify, broken(falsify_doc, lambda d: d["worst"][0].pop("config")), "falsify whose worst has no config")

for f in failures:
    print("FAIL:", f)
checked = 10 + 4 + 5 + len(glob.glob(os.path.join(source, "configs", "*.json"))) + len(records) + len(lines)
print(f"schemas: {checked} documents checked, 31 broken ones tried; {len(failures)} failure(s)")
sys.exit(1 if failures else 0)
