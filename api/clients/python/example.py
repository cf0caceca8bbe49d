#!/usr/bin/env python3
"""Submit a job to a reorient server, follow it, and fetch what it produced.

    python3 api/clients/python/example.py --server http://127.0.0.1:8080 \
        --spec configs/assets_sample_small.json --set config.num_points=4096 --out results/

Writes OUT/job.json (the final record), OUT/metrics.csv and every artifact of the job under
OUT/artifacts/. Exit status 0 when the job succeeded, 1 otherwise.
"""

import argparse
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from reorient_client import ApiError, Client  # noqa: E402


def apply_set(spec, assignment):
    """--set a.b.c=value (value parsed as JSON when it is JSON, else taken as a string)."""
    path, sep, value = assignment.partition("=")
    if not sep or not path:
        raise SystemExit("--set expects path=value, got %r" % assignment)
    try:
        value = json.loads(value)
    except ValueError:
        pass
    node = spec
    keys = path.split(".")
    for k in keys[:-1]:
        node = node.setdefault(k, {})
    node[keys[-1]] = value


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--server", default=os.environ.get("REORIENT_SERVER", "http://127.0.0.1:8080"))
    ap.add_argument("--token", default=os.environ.get("REORIENT_TOKEN"))
    ap.add_argument("--spec", help="a spec file; default: a small assets.sample job")
    ap.add_argument("--set", action="append", default=[], help="override, e.g. config.seed=3")
    ap.add_argument("--out", default="example-results")
    args = ap.parse_args()

    if args.spec:
        with open(args.spec) as f:
            spec = json.load(f)
    else:
        spec = {"kind": "assets.sample", "config": {"object": "pear", "num_points": 2048}}
    for s in args.set:
        apply_set(spec, s)

    client = Client(args.server, token=args.token)
    print("server", client.version()["version"], "kinds:",
          ", ".join(k["kind"] for k in client.kinds()))
    try:
        job_id = client.submit(spec)
    except ApiError as e:
        print("rejected:", e, "(field %s)" % e.field if e.field else "", file=sys.stderr)
        return 2
    print("submitted job", job_id)

    def progress(p):
        eta = "" if p.get("eta_s") is None else " ETA %.0fs" % p["eta_s"]
        print("  %5.1f%% %s%s" % (100 * p["fraction"], p["message"], eta))

    job = client.wait(job_id, on_progress=progress, on_log=lambda l: print("  |", l))
    print("job", job_id, job["state"], job.get("error") or "")

    os.makedirs(os.path.join(args.out, "artifacts"), exist_ok=True)
    with open(os.path.join(args.out, "job.json"), "w") as f:
        json.dump(job, f, indent=2)
    with open(os.path.join(args.out, "metrics.csv"), "w") as f:
        f.write(client.metrics(job_id, fmt="csv"))
    for a in client.artifacts(job_id):
        dest = os.path.join(args.out, "artifacts", a["path"])
        os.makedirs(os.path.dirname(dest), exist_ok=True)
        client.download_artifact(job_id, a["path"], dest)
        print("  artifact", a["path"], a["size"], "bytes")
    return 0 if job["state"] == "succeeded" else 1


if __name__ == "__main__":
    sys.exit(main())
