#!/usr/bin/env python3
"""Fails if the workspace's crate graph has an edge ARCHITECTURE.md forbids.

Reads `cargo metadata` (the dependencies each workspace crate declares, with their kind)
and checks, over normal and build dependencies followed transitively:
  - the console wing depends on no ambulance crate, and the ambulance wing on no console
    crate: both stand on the shared floor only;
  - the shared floor depends on neither wing;
  - the agent library runs whatever hardware it is given: it does not depend on the
    simulator (the agent program builds the drivers);
  - only the loopback program (teleecho-master) sees both wings;
  - nothing but tests, benchmarks and fuzzing depends on the test crates, and no product
    crate depends on a program's crate.
Dev-dependencies may reach the test support, but a console crate's tests still do not use
the ambulance's crates.

Usage: .ci/crate-graph.py [--metadata FILE]   (default: runs cargo metadata)
"""
import json
import subprocess
import sys

FLOOR = {
    "teleecho-protocol", "teleecho-link", "teleecho-dataplane", "teleecho-cloud", "teleecho-draco",
    "teleecho-geometry", "teleecho-robot-model", "teleecho-body",
}
CONSOLE = {"teleecho-master-core", "teleecho-viewport", "teleecho-haptic", "teleecho-console"}
AMBULANCE = {"teleecho-slave-core", "teleecho-slave-sim", "teleecho-slave-agent", "teleecho-slave"}
LOOPBACK = {"teleecho-master"}
TEST_SUPPORT = {"teleecho-testkit"}
TEST_ONLY = {"teleecho-tests", "teleecho-fuzz"}
PROGRAMS = {"teleecho-master", "teleecho-slave"}

# (crate, what it may not reach over normal/build edges, why)
RULES = []
for c in CONSOLE:
    RULES.append((c, AMBULANCE | LOOPBACK | TEST_SUPPORT | TEST_ONLY,
                  "the console stands on the shared floor, never on the ambulance"))
for c in AMBULANCE:
    RULES.append((c, CONSOLE | LOOPBACK | TEST_ONLY,
                  "the ambulance stands on the shared floor, never on the console"))
for c in FLOOR:
    RULES.append((c, CONSOLE | AMBULANCE | LOOPBACK | TEST_SUPPORT | TEST_ONLY,
                  "the shared floor is below both wings"))
RULES.append(("teleecho-slave-agent", {"teleecho-slave-sim"} | TEST_SUPPORT,
              "the agent library runs whatever hardware it is given; the program builds it"))
RULES.append(("teleecho-slave-sim", {"teleecho-slave-agent", "teleecho-slave"},
              "the simulator is one more driver below the agent"))
RULES.append(("teleecho-slave-core", {"teleecho-slave-sim", "teleecho-slave-agent",
                                      "teleecho-slave"} | TEST_SUPPORT,
              "the ambulance's core is sans-IO and knows no simulator"))
# Only the agent program may take the test support (its benchmarks' free ports).
for c in AMBULANCE - {"teleecho-slave"}:
    RULES.append((c, TEST_SUPPORT, "test support is for tests and benchmarks"))
for c in FLOOR | CONSOLE | AMBULANCE | LOOPBACK | TEST_SUPPORT:
    RULES.append((c, PROGRAMS - {c} - (LOOPBACK if c in LOOPBACK else set()),
                  "no crate builds on a program's crate"))
# Dev-dependencies: a console crate's tests do not use the ambulance's crates either.
DEV_RULES = [(c, AMBULANCE | LOOPBACK, "the console's tests use no ambulance crate")
             for c in CONSOLE]


def metadata(argv):
    if "--metadata" in argv:
        with open(argv[argv.index("--metadata") + 1], encoding="utf-8") as f:
            return json.load(f)
    out = subprocess.run(
        ["cargo", "metadata", "--format-version", "1", "--no-deps", "--locked"],
        check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def main(argv):
    meta = metadata(argv)
    workspace = {p["name"] for p in meta["packages"]}
    known = FLOOR | CONSOLE | AMBULANCE | LOOPBACK | TEST_SUPPORT | TEST_ONLY
    errors = []
    for name in sorted(workspace - known):
        errors.append(f"{name}: not placed in a wing, the floor or the tests "
                      f"(add it to .ci/crate-graph.py and ARCHITECTURE.md)")
    normal, dev = {}, {}
    for p in meta["packages"]:
        for d in p["dependencies"]:
            if d["name"] not in workspace:
                continue
            target = dev if d["kind"] == "dev" else normal
            target.setdefault(p["name"], set()).add(d["name"])

    def reach(start):
        seen, todo, parent = set(), [start], {}
        while todo:
            n = todo.pop()
            for m in normal.get(n, ()):
                if m not in seen:
                    seen.add(m)
                    parent[m] = n
                    todo.append(m)
        return seen, parent

    def path(parent, start, end):
        chain = [end]
        while chain[-1] != start:
            chain.append(parent[chain[-1]])
        return " -> ".join(reversed(chain))

    for crate, forbidden, why in RULES:
        if crate not in workspace:
            continue
        seen, parent = reach(crate)
        for bad in sorted(seen & forbidden):
            errors.append(f"{path(parent, crate, bad)}: forbidden ({why})")
    for crate, forbidden, why in DEV_RULES:
        for bad in sorted(dev.get(crate, set()) & forbidden):
            errors.append(f"{crate} -(dev)-> {bad}: forbidden ({why})")
    if errors:
        print("crate graph: forbidden edges", file=sys.stderr)
        for e in errors:
            print(f"  {e}", file=sys.stderr)
        return 1
    print(f"crate graph: {len(workspace)} crates, no forbidden edge")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
