"""Drives api/clients/python/reorient_client.py against a running server (run by
tests/server/client_test.cpp): python3 python_client_check.py SOURCE_DIR SERVER_URL WORK_DIR.
Prints "ok" and exits 0 when every check passed; an AssertionError otherwise."""

import os
import sys
import threading
import time

source_dir, url, work = sys.argv[1], sys.argv[2], sys.argv[3]
sys.path.insert(0, os.path.join(source_dir, "api", "clients", "python"))
from reorient_client import ApiError, Client, parse_sse  # noqa: E402

c = Client(url)
assert c.health()["status"] == "ok"
assert any(k["kind"] == "assets.sample" for k in c.kinds())

# An invalid spec is an ApiError naming the field.
try:
    c.submit({"kind": "assets.sample", "config": {"num_points": -5}})
    raise AssertionError("an invalid spec was accepted")
except ApiError as e:
    assert e.status == 422 and e.field == "config.num_points", e

# Idempotent submit.
spec = {"kind": "assets.sample", "config": {"num_points": 400, "seed": 9}}
a = c.submit(spec, idempotency_key="py-1")
assert c.submit(spec, idempotency_key="py-1") == a

# wait() follows the events to the end; metrics and artifacts come back.
progress = []
job = c.wait(a, on_progress=progress.append, timeout=60)
assert job["state"] == "succeeded", job
assert job["summary"]["num_points"] == 400
assert c.metrics(a) == [] and c.metrics(a, fmt="csv").startswith("step,name,value,wall_time")
paths = {x["path"] for x in c.artifacts(a)}
assert {"cloud.ply", "preview.png"} <= paths, paths
ply = c.artifact(a, "cloud.ply")
assert ply.startswith(b"ply\n") and b"element vertex 400" in ply
assert c.latest_frame(a)[1:4] == b"PNG"
assert "faces" in c.log(a)

# A replay in two halves (stop, then resume from the last id) equals the whole stream.
whole = list(c.events(a))
first = []
for ev in c.events(a):
    first.append(ev)
    if len(first) == 3:
        break
rest = list(c.events(a, last_event_id=first[-1].id))
assert [e.id for e in first + rest] == [e.id for e in whole]
assert whole[-1].type == "state" and whole[-1].data["state"] == "succeeded"
assert list(parse_sse(["id: 1\n", "event: x\n", "data: a\n", "data: b\n", "\n"])) == [("1", "x", "a\nb")]

# Cancel and resume a job held in `running` by a FIFO mesh.
fifo = os.path.join(work, "gate.obj")
os.mkfifo(fifo)
b = c.submit({"kind": "assets.sample", "config": {"mesh_path": fifo, "num_points": 100}})
deadline = time.time() + 30
while c.job(b)["state"] != "running":
    assert time.time() < deadline, "job never started"
    time.sleep(0.05)
states = []
follower = threading.Thread(target=lambda: states.extend(
    e.data["state"] for e in c.events(b, types=["state"])))
follower.start()
assert c.cancel(b)["cancel_requested"] is True
follower.join(30)
assert not follower.is_alive(), "the event stream did not end with the job"
assert states[-1] == "cancelled", states
try:
    c.cancel(b)
    raise AssertionError("cancelling a cancelled job was accepted")
except ApiError as e:
    assert e.status == 409
os.remove(fifo)
with open(fifo, "w") as f:
    f.write("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n")
assert c.resume(b)["state"] == "queued"
job = c.wait(b, timeout=60)
assert job["state"] == "succeeded" and job["attempt"] == 1, job
c.delete(b)
try:
    c.job(b)
    raise AssertionError("a deleted job is still there")
except ApiError as e:
    assert e.status == 404

# An interactive session: its control token steers it; a bad control names the member.
session = {"kind": "sim.interactive",
           "config": {"checkpoint": os.path.join(source_dir, "models", "policy_teacher_small",
                                                  "policy_best.pt"),
                      "cloud_rate": 0, "frame_rate": 5, "max_duration_s": 60,
                      "viewer": {"width": 64, "height": 48}}}
s_id, token = c.start_session(session)
assert len(token) == 32, token
sent = c.control(s_id, token, action="set_goal", axis=[0, 0, 1], angle=0.3, relative=True)
assert sent["control"]["relative"] is True and sent["job_id"] == s_id, sent
try:
    c.control(s_id, token, action="speed", factor=100)
    raise AssertionError("a speed of 100 was accepted")
except ApiError as e:
    assert e.status == 422 and e.field == "factor", e
try:
    c.control(s_id, "0" * 32, action="pause")
    raise AssertionError("a foreign token was accepted")
except ApiError as e:
    assert e.status == 403, e
c.cancel(s_id)
assert c.wait(s_id, timeout=60)["state"] == "cancelled"
print("ok")
