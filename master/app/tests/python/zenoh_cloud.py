"""A Python console for the point-cloud stream (master/app/tests/cloud_stream.rs): the
eclipse-zenoh client subscribes to teleecho/<fleet>/<ambulance>/cloud on an ambulance,
takes one frame, decodes the payload with DracoPy and checks it against the frame's JSON
metadata (the sample's attachment).

  probe                              exit 0 if zenoh, DracoPy and numpy import
  receive ENDPOINT KEY TIMEOUT_S     print one JSON line describing the first frame

Exits 1 with a message on stderr if no frame arrives or a check fails.
"""

import json
import sys
import threading


def probe():
    import DracoPy  # noqa: F401
    import numpy  # noqa: F401
    import zenoh  # noqa: F401
    from importlib.metadata import version

    print(json.dumps({"eclipse-zenoh": version("eclipse-zenoh"), "dracopy": version("DracoPy")}))


def receive(endpoint: str, key: str, timeout_s: float):
    import DracoPy
    import numpy as np
    import zenoh

    config = zenoh.Config()
    config.insert_json5("mode", '"client"')
    config.insert_json5("connect/endpoints", json.dumps([endpoint]))
    config.insert_json5("scouting/multicast/enabled", "false")
    got = {}
    done = threading.Event()

    def on_sample(sample):
        if done.is_set():
            return
        if sample.attachment is None:
            got["error"] = "no attachment"
        else:
            got["meta"] = json.loads(sample.attachment.to_bytes().decode("utf-8"))
            got["payload"] = sample.payload.to_bytes()
        done.set()

    with zenoh.open(config) as session:
        subscriber = session.declare_subscriber(key, on_sample)
        arrived = done.wait(timeout_s)
        subscriber.undeclare()
    if not arrived:
        fail(f"no sample on {key} within {timeout_s} s")
    if "error" in got:
        fail(got["error"])
    meta = got["meta"]
    cloud = DracoPy.decode(got["payload"])
    points = np.asarray(cloud.points, dtype=np.float64).reshape(-1, 3)
    if points.shape[0] != meta["codec"]["point_count"]:
        fail(f"{points.shape[0]} points decoded, metadata says {meta['codec']['point_count']}")
    print(
        json.dumps(
            {
                "sequence": meta["sequence"],
                "frame": meta["frame"],
                "cameras": meta["camera_ids"],
                "points": int(points.shape[0]),
                "step_m": meta["codec"]["step_m"],
                "min": points.min(axis=0).tolist(),
                "max": points.max(axis=0).tolist(),
                "mean": points.mean(axis=0).tolist(),
            }
        )
    )


def fail(message: str):
    print(message, file=sys.stderr)
    sys.exit(1)


if __name__ == "__main__":
    if sys.argv[1:2] == ["probe"]:
        probe()
    elif sys.argv[1:2] == ["receive"] and len(sys.argv) == 5:
        receive(sys.argv[2], sys.argv[3], float(sys.argv[4]))
    else:
        fail(__doc__)
