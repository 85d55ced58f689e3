"""rosbags side of the CDR interop test (dataplane/tests/rosbags_interop.rs).

  probe        exit 0 if rosbags imports, print its version
  check DIR    for each entry of DIR/manifest.json
                 {"name", "type", "expect" (field values or null)}
               plus {"definitions": {type name: .msg text}} for types outside the
               ROS 2 Humble store: deserialise DIR/<name>.cdr with rosbags, compare the
               fields with "expect", serialise the message again with rosbags and
               require the same bytes, and write the big-endian serialisation to
               DIR/<name>.be.cdr for the Rust side to decode

Prints one JSON line with the result; exits 1 on a failed check.
"""

import dataclasses
import json
import sys
from pathlib import Path


def probe():
    from importlib.metadata import version

    import rosbags  # noqa: F401

    print(json.dumps({"rosbags": version("rosbags")}))


def plain(value):
    """A rosbags message as JSON-like values: dicts, lists, numbers, strings.

    rosbags lists a message's constants (upper case in ROS 2, e.g. PointField.FLOAT32)
    among its dataclass fields; they are not on the wire and are left out.
    """
    if dataclasses.is_dataclass(value):
        return {
            f.name: plain(getattr(value, f.name))
            for f in dataclasses.fields(value)
            if not f.name.startswith("__") and not f.name.isupper()
        }
    if hasattr(value, "tolist"):  # numpy arrays of primitives
        return value.tolist()
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    return value


def check(out: Path):
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    manifest = json.loads((out / "manifest.json").read_text())
    store = get_typestore(Stores.ROS2_HUMBLE)
    for name, text in manifest.get("definitions", {}).items():
        store.register(get_types_from_msg(text, name))
    checked = []
    for entry in manifest["messages"]:
        name, typename = entry["name"], entry["type"]
        ours = (out / f"{name}.cdr").read_bytes()
        message = store.deserialize_cdr(ours, typename)
        if entry["expect"] is not None and plain(message) != entry["expect"]:
            fail(f"{name}: rosbags read {plain(message)!r}, expected {entry['expect']!r}")
        theirs = bytes(store.serialize_cdr(message, typename))
        if theirs != ours:
            fail(f"{name}: rosbags writes {theirs.hex(' ')}, we wrote {ours.hex(' ')}")
        big = bytes(store.serialize_cdr(message, typename, little_endian=False))
        (out / f"{name}.be.cdr").write_bytes(big)
        checked.append(name)
    print(json.dumps({"ok": True, "checked": checked}))


def fail(message: str):
    print(json.dumps({"ok": False, "error": message}))
    sys.exit(1)


def main(argv):
    if argv[:1] == ["probe"]:
        probe()
    elif argv[:1] == ["check"] and len(argv) == 2:
        check(Path(argv[1]))
    else:
        print(__doc__, file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    main(sys.argv[1:])
