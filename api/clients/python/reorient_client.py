"""A client of the reorient experiment server (standard library only, Python >= 3.8).

    from reorient_client import Client
    c = Client("http://127.0.0.1:8080", token=None)
    job_id = c.submit({"kind": "assets.sample", "config": {"num_points": 2048}})
    job = c.wait(job_id, on_progress=lambda p: print(p["fraction"], p["message"]))
    rows = c.metrics(job_id)                      # every metric row, all pages
    c.download_artifact(job_id, "cloud.ply", "cloud.ply")

Errors of the server (application/problem+json) raise ApiError with .status, .title,
.detail and .field; an unreachable server raises OSError (urllib.error.URLError).
"""

import http.client
import json
import struct
import time
import urllib.error
import urllib.parse
import urllib.request

TERMINAL_STATES = ("succeeded", "failed", "cancelled", "interrupted")


class ApiError(Exception):
    """A 4xx/5xx answer of the server, with its problem document."""

    def __init__(self, status, problem):
        self.status = status
        self.problem = problem if isinstance(problem, dict) else {"detail": str(problem)}
        self.title = self.problem.get("title", "")
        self.detail = self.problem.get("detail", "")
        self.field = self.problem.get("field")
        super().__init__("%d %s: %s" % (status, self.title, self.detail))


class Event:
    """One server-sent event: id (int), type (metric, progress, state, ...), data (dict)."""

    __slots__ = ("id", "type", "data")

    def __init__(self, id, type, data):
        self.id, self.type, self.data = id, type, data

    def __repr__(self):
        return "Event(%r, %r, %r)" % (self.id, self.type, self.data)


def parse_sse(lines):
    """Yields (id, type, data) from an iterable of text lines (WHATWG event-stream rules)."""
    ev_id, ev_type, data = None, "message", []
    for raw in lines:
        line = raw.rstrip("\r\n")
        if not line:
            if data:
                yield ev_id, ev_type, "\n".join(data)
            ev_id, ev_type, data = None, "message", []
            continue
        if line.startswith(":"):
            continue
        field, _, value = line.partition(":")
        if value.startswith(" "):
            value = value[1:]
        if field == "data":
            data.append(value)
        elif field == "event":
            ev_type = value
        elif field == "id":
            ev_id = value


def decode_rcld(buf):
    """Decodes a binary cloud (GET .../clouds/{sid}): returns (sizes, xyz, rgb) where xyz is a
    list of (x, y, z) floats and rgb a list of (r, g, b) bytes, cloud after cloud."""
    if buf[:4] != b"RCLD":
        raise ValueError("not an RCLD buffer")
    version, count, stride, groups = struct.unpack_from("<4I", buf, 4)
    if version != 1 or stride != 3:
        raise ValueError("unsupported RCLD version %d / stride %d" % (version, stride))
    sizes = list(struct.unpack_from("<%dI" % groups, buf, 20))
    off = 20 + 4 * groups
    flat = struct.unpack_from("<%df" % (3 * count), buf, off)
    colours = buf[off + 12 * count: off + 15 * count]
    xyz = [flat[i:i + 3] for i in range(0, 3 * count, 3)]
    rgb = [tuple(colours[i:i + 3]) for i in range(0, 3 * count, 3)]
    return sizes, xyz, rgb


class Client:
    def __init__(self, url="http://127.0.0.1:8080", token=None, timeout=30.0):
        parsed = urllib.parse.urlsplit(url)
        if parsed.scheme != "http" or not parsed.hostname:
            raise ValueError("server URL must look like http://HOST:PORT, got %r" % url)
        self.url = url.rstrip("/")
        self.host, self.port = parsed.hostname, parsed.port or 80
        self.token = token
        self.timeout = timeout

    # --- plumbing ------------------------------------------------------------------------
    def _headers(self, extra=None):
        h = {"Accept": "application/json"}
        if self.token:
            h["Authorization"] = "Bearer " + self.token
        h.update(extra or {})
        return h

    def request(self, method, path, body=None, headers=None, raw=False):
        """One request; returns the decoded JSON (or bytes with raw=True)."""
        data = None
        hdrs = self._headers(headers)
        if body is not None:
            data = body if isinstance(body, bytes) else json.dumps(body).encode()
            hdrs.setdefault("Content-Type", "application/json")
        req = urllib.request.Request(self.url + path, data=data, headers=hdrs, method=method)
        try:
            with urllib.request.urlopen(req, timeout=self.timeout) as res:
                payload = res.read()
                if raw:
                    return payload
                return json.loads(payload) if payload else None
        except urllib.error.HTTPError as e:
            text = e.read()
            try:
                problem = json.loads(text)
            except ValueError:
                problem = {"detail": text.decode("utf-8", "replace")}
            raise ApiError(e.code, problem) from None

    @staticmethod
    def _query(**params):
        q = {k: v for k, v in params.items() if v is not None}
        return ("?" + urllib.parse.urlencode(q)) if q else ""

    # --- the API -------------------------------------------------------------------------
    def health(self):
        return self.request("GET", "/api/health")

    def version(self):
        return self.request("GET", "/api/version")

    def kinds(self):
        return self.request("GET", "/api/kinds")

    def submit(self, spec, idempotency_key=None):
        """Submits a spec {"kind", "config", "name"?, "limits"?}; returns the job id."""
        headers = {"Idempotency-Key": idempotency_key} if idempotency_key else None
        return self.request("POST", "/api/jobs", spec, headers)["id"]

    def start_session(self, spec, idempotency_key=None):
        """Submits an interactive session (kind sim.interactive); returns (job id, control
        token). Only the token's holder may send the session controls."""
        headers = {"Idempotency-Key": idempotency_key} if idempotency_key else None
        answer = self.request("POST", "/api/jobs", spec, headers)
        return answer["id"], answer["control_token"]

    def control(self, job_id, control_token, **body):
        """Sends a session one control, e.g. control(7, token, action="set_goal",
        axis=[0, 0, 1], angle=0.3, relative=True); returns {"control_id", "job_id",
        "control"} (the control as the server normalised it)."""
        return self.request("POST", "/api/jobs/%d/controls" % job_id, body,
                            {"X-Control-Token": control_token})

    def jobs(self, state=None, kind=None, limit=100, offset=0):
        return self.request("GET", "/api/jobs" + self._query(state=state, kind=kind,
                                                              limit=limit, offset=offset))

    def job(self, job_id):
        return self.request("GET", "/api/jobs/%d" % job_id)

    def cancel(self, job_id):
        return self.request("POST", "/api/jobs/%d/cancel" % job_id)

    def resume(self, job_id):
        return self.request("POST", "/api/jobs/%d/resume" % job_id)

    def delete(self, job_id):
        return self.request("DELETE", "/api/jobs/%d" % job_id)

    def log(self, job_id, tail=None):
        return self.request("GET", "/api/jobs/%d/log" % job_id + self._query(tail=tail),
                            raw=True).decode("utf-8", "replace")

    def metrics(self, job_id, name=None, since_step=None, fmt="json", page_size=10000):
        """Every metric row (following pages): a list of dicts, or CSV text with fmt="csv"."""
        if fmt not in ("json", "csv"):
            raise ValueError("fmt must be json or csv")
        base = "/api/jobs/%d/metrics" % job_id
        if fmt == "csv":
            return self.request("GET", base + self._query(name=name, since_step=since_step,
                                                          format="csv", limit=100000),
                                raw=True).decode()
        rows, after = [], 0
        while True:
            page = self.request("GET", base + self._query(name=name, since_step=since_step,
                                                          after_id=after, limit=page_size))
            rows.extend(page["metrics"])
            if page["next_after_id"] is None:
                return rows
            after = page["next_after_id"]

    def artifacts(self, job_id):
        return self.request("GET", "/api/jobs/%d/artifacts" % job_id)["artifacts"]

    def artifact(self, job_id, path):
        quoted = urllib.parse.quote(path)
        return self.request("GET", "/api/jobs/%d/artifacts/%s" % (job_id, quoted), raw=True)

    def download_artifact(self, job_id, path, dest):
        data = self.artifact(job_id, path)
        with open(dest, "wb") as f:
            f.write(data)
        return dest

    def snapshots(self, job_id, kind=None):
        return self.request("GET", "/api/jobs/%d/snapshots" % job_id +
                            self._query(kind=kind))["snapshots"]

    def cloud(self, job_id, sid="latest", fmt="rcld"):
        """Cloud bytes (RCLD; decode with decode_rcld) or PLY bytes with fmt="ply"."""
        return self.request("GET", "/api/jobs/%d/clouds/%s" % (job_id, sid) +
                            self._query(format=None if fmt == "rcld" else fmt), raw=True)

    def latest_frame(self, job_id, name=None):
        return self.request("GET", "/api/jobs/%d/frames/latest" % job_id +
                            self._query(name=name), raw=True)

    def events(self, job_id, last_event_id=None, types=None, max_reconnects=20):
        """Yields Event objects until the job is finished and every event was sent; reconnects
        with Last-Event-ID when the connection drops, so no event is missed or repeated."""
        path = "/api/jobs/%d/events" % job_id
        if types:
            path += "?types=" + ",".join(types)
        last = last_event_id
        failures = 0
        while True:
            conn = http.client.HTTPConnection(self.host, self.port, timeout=60)
            try:
                headers = self._headers({"Accept": "text/event-stream"})
                if last is not None:
                    headers["Last-Event-ID"] = str(last)
                conn.request("GET", path, headers=headers)
                res = conn.getresponse()
                if res.status != 200:
                    text = res.read()
                    if res.status == 503 and failures < max_reconnects:
                        failures += 1
                        time.sleep(float(res.getheader("Retry-After", "1")))
                        continue
                    try:
                        problem = json.loads(text)
                    except ValueError:
                        problem = {"detail": text.decode("utf-8", "replace")}
                    raise ApiError(res.status, problem)
                lines = (raw.decode("utf-8", "replace") for raw in iter(res.readline, b""))
                for ev_id, ev_type, data in parse_sse(lines):
                    failures = 0
                    if ev_id is not None:
                        last = int(ev_id)
                    yield Event(last, ev_type, json.loads(data))
                return  # the server ended the stream: the job is over
            except (OSError, http.client.HTTPException):
                failures += 1
                if failures > max_reconnects:
                    raise
                time.sleep(min(2.0, 0.2 * failures))
            finally:
                conn.close()

    def wait(self, job_id, on_progress=None, on_log=None, timeout=None):
        """Follows the job until it ends; returns the final job record. on_progress gets
        {"fraction", "message", "eta_s"}, on_log each log line."""
        deadline = None if timeout is None else time.monotonic() + timeout
        for ev in self.events(job_id, types=("state", "progress", "log")):
            if ev.type == "progress" and on_progress:
                on_progress(ev.data)
            elif ev.type == "log" and on_log:
                on_log(ev.data.get("line", ""))
            if deadline is not None and time.monotonic() > deadline:
                raise TimeoutError("job %d still running after %s s" % (job_id, timeout))
        return self.job(job_id)
