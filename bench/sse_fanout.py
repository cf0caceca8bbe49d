#!/usr/bin/env python3
"""SSE fan-out check of a running reorient server (standard library only).

    python3 bench/sse_fanout.py --server http://127.0.0.1:PORT --data DATA_DIR \
        [--clients 20] [--rate 1000] [--seconds 10]

A producer stands in for a job process: it adds a `running` job to the server's store
(DATA/reorient.db) and writes `rate` metric rows per second the way a job process's JobWriter
does (one transaction every 100 ms), then records the job `succeeded`. `clients` SSE clients
follow /api/jobs/ID/events from the start; each must receive every metric, in id order, and its
stream must end after the final state. Prints one JSON line with the result.
"""

import argparse
import http.client
import json
import sqlite3
import sys
import threading
import time
import urllib.parse


def producer(db_path, rate, seconds, job_ready, result):
    db = sqlite3.connect(db_path, timeout=30, isolation_level=None)
    now = time.time()
    spec = json.dumps({"kind": "bench.fanout", "config": {}})
    db.execute("BEGIN IMMEDIATE")
    cur = db.execute(
        "INSERT INTO jobs(kind, name, spec, state, created_at, queued_at, started_at) "
        "VALUES('bench.fanout', 'sse fan-out producer', ?, 'running', ?, ?, ?)",
        (spec, now, now, now))
    job_id = cur.lastrowid
    db.execute("INSERT INTO events(job_id, type, time, data) VALUES(?, 'state', ?, ?)",
               (job_id, now, json.dumps({"state": "running"})))
    db.execute("COMMIT")
    result["job_id"] = job_id
    job_ready.set()
    time.sleep(0.5)  # let the clients connect
    per_batch = rate // 10
    step, t0 = 0, time.time()
    for batch in range(seconds * 10):
        target = t0 + (batch + 1) * 0.1
        rows = [(job_id, time.time(), step + i, "loss", 1.0 / (1 + step + i))
                for i in range(per_batch)]
        step += per_batch
        db.execute("BEGIN IMMEDIATE")
        db.executemany("INSERT INTO events(job_id, type, time, step, name, value) "
                       "VALUES(?, 'metric', ?, ?, ?, ?)", rows)
        db.execute("COMMIT")
        delay = target - time.time()
        if delay > 0:
            time.sleep(delay)
    result["produce_s"] = time.time() - t0
    end = time.time()
    db.execute("BEGIN IMMEDIATE")
    db.execute("UPDATE jobs SET state = 'succeeded', finished_at = ?, progress = 1.0 WHERE id = ?",
               (end, job_id))
    db.execute("INSERT INTO events(job_id, type, time, data) VALUES(?, 'state', ?, ?)",
               (job_id, end, json.dumps({"state": "succeeded"})))
    db.execute("COMMIT")
    result["metrics"] = step
    db.close()


def client(host, port, job_id, out, idx):
    stats = {"metrics": 0, "in_order": True, "ended": False, "latencies": [], "error": None}
    out[idx] = stats
    try:
        conn = http.client.HTTPConnection(host, port, timeout=60)
        conn.request("GET", "/api/jobs/%d/events" % job_id, headers={"Accept": "text/event-stream"})
        res = conn.getresponse()
        if res.status != 200:
            stats["error"] = "HTTP %d" % res.status
            return
        last_id, ev_type, data = 0, None, None
        for raw in iter(res.readline, b""):
            line = raw.decode().rstrip("\r\n")
            if line.startswith("id: "):
                ev_id = int(line[4:])
                stats["in_order"] &= ev_id > last_id
                last_id = ev_id
            elif line.startswith("event: "):
                ev_type = line[7:]
            elif line.startswith("data: "):
                data = line[6:]
            elif not line and data is not None:
                if ev_type == "metric":
                    stats["metrics"] += 1
                    stats["latencies"].append(time.time() - json.loads(data)["wall_time"])
                ev_type, data = None, None
        stats["ended"] = True
        conn.close()
    except Exception as e:  # reported, not raised: the check sums up every client
        stats["error"] = repr(e)


def pct(values, p):
    if not values:
        return None
    s = sorted(values)
    return s[min(len(s) - 1, int(p / 100.0 * len(s)))]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--server", required=True)
    ap.add_argument("--data", required=True, help="the server's --data directory")
    ap.add_argument("--clients", type=int, default=20)
    ap.add_argument("--rate", type=int, default=1000, help="metric rows per second")
    ap.add_argument("--seconds", type=int, default=10)
    args = ap.parse_args()
    u = urllib.parse.urlsplit(args.server)

    ready, result = threading.Event(), {}
    prod = threading.Thread(target=producer, args=(args.data + "/reorient.db", args.rate,
                                                   args.seconds, ready, result))
    prod.start()
    ready.wait(30)
    stats = [None] * args.clients
    threads = [threading.Thread(target=client, args=(u.hostname, u.port, result["job_id"], stats, i))
               for i in range(args.clients)]
    t0 = time.time()
    for t in threads:
        t.start()
    prod.join()
    for t in threads:
        t.join(120)
    wall = time.time() - t0
    lat = [x for s in stats for x in s["latencies"]]
    ok = all(s["metrics"] == result["metrics"] and s["in_order"] and s["ended"] and not s["error"]
             for s in stats)
    report = {
        "bench": "sse_fanout", "clients": args.clients, "rate_per_s": args.rate,
        "metrics_written": result["metrics"], "produce_s": round(result["produce_s"], 2),
        "received_min": min(s["metrics"] for s in stats),
        "received_max": max(s["metrics"] for s in stats),
        "all_complete_in_order": ok,
        "delivered_events_per_s": round(sum(s["metrics"] for s in stats) / wall),
        "latency_p50_ms": round(1000 * pct(lat, 50), 1) if lat else None,
        "latency_p99_ms": round(1000 * pct(lat, 99), 1) if lat else None,
        "errors": [s["error"] for s in stats if s["error"]],
    }
    print(json.dumps(report))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
