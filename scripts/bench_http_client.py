"""Sequential round trips over one http.client connection: echo (the floor) and session steps.

Run by `servoarena-bench bench-http` against the server it starts: python3 - URL STEPS. Prints one
JSON line per figure. Standard library only.
"""
import http.client
import json
import sys
import time
import urllib.parse


def main():
    url, steps = sys.argv[1], int(sys.argv[2])
    u = urllib.parse.urlparse(url)
    conn = http.client.HTTPConnection(u.hostname, u.port)
    headers = {"content-type": "application/json"}

    def call(method, path, body=None):
        conn.request(method, path, body=None if body is None else json.dumps(body), headers=headers)
        r = conn.getresponse()
        data = r.read()
        if r.status >= 300:
            raise SystemExit(f"{method} {path}: {r.status} {data[:200]!r}")
        return json.loads(data) if data else None

    sid = call("POST", "/v1/sessions", {"env_id": "ThreePoints-FreeCamera-v1"})["session_id"]
    call("POST", f"/v1/sessions/{sid}/reset", {"seed": 0})
    action = {"action": [0.001, 0.0, 0.0, 0.0, 0.0, 0.0]}
    # Echo and step alternate, each timed on its own, so that the machine's drift hits both alike.
    spent = {"echo": 0.0, "step": 0.0}
    for _ in range(steps):
        t = time.perf_counter()
        call("POST", "/v1/echo", action)
        spent["echo"] += time.perf_counter() - t
        t = time.perf_counter()
        r = call("POST", f"/v1/sessions/{sid}/step", action)
        spent["step"] += time.perf_counter() - t
        if r["terminated"] or r["truncated"]:
            call("POST", f"/v1/sessions/{sid}/reset", {})
    for name in ["echo", "step"]:
        print(json.dumps({"client": "python http.client", "endpoint": name, "round_trips_per_s": steps / spent[name]}))
    call("DELETE", f"/v1/sessions/{sid}")


if __name__ == "__main__":
    main()
