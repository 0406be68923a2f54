"""The servoarena HTTP API from Python: one keep-alive connection, JSON in and out, and the two
backends (a session, a batch) that give the envs the same calls as the native ones."""

import http.client
import json
import threading
import urllib.parse

import numpy as np


class RemoteError(Exception):
    """A structured error from the server: ``status``, ``code`` (e.g. ``bad_action``), ``message``."""

    def __init__(self, status, body):
        self.status = status
        self.code = body.get("code", "unknown")
        self.message = body.get("message", "")
        self.body = body
        super().__init__(f"{status} {self.code}: {self.message}")


class RemoteValueError(RemoteError, ValueError):
    """Refused input (400, 401, 404, 413, 415, 422): nothing changed on the server."""


class RemoteStateError(RemoteError, RuntimeError):
    """The call does not fit the session's state (409 not reset / episode over, 410 gone, 429)."""


class Client:
    """JSON over one persistent HTTP/1.1 connection; reconnects once if the server closed it.
    One call at a time: a call from a second thread while one is in flight is refused, as the
    in-process env refuses it, rather than interleaved on the connection."""

    def __init__(self, url, timeout=30.0, token=None):
        parts = urllib.parse.urlsplit(url if "//" in url else f"http://{url}")
        if parts.scheme != "http":
            raise ValueError(f"only http:// URLs are supported, got {url!r}")
        self.host, self.port = parts.hostname, parts.port or 80
        self.prefix = parts.path.rstrip("/")
        self.timeout = timeout
        self._auth = {"Authorization": f"Bearer {token}"} if token else {}
        self._conn = None
        self._busy = threading.Lock()

    def _connection(self):
        if self._conn is None:
            self._conn = http.client.HTTPConnection(self.host, self.port, timeout=self.timeout)
        return self._conn

    def request(self, method, path, body=None):
        """The decoded JSON answer (None for 204); a RemoteError for any 4xx or 5xx."""
        data = None if body is None else json.dumps(body, allow_nan=False).encode()
        headers = {"Content-Type": "application/json"} if data is not None else {}
        headers.update(self._auth)
        if not self._busy.acquire(blocking=False):
            raise RuntimeError("the env is in use by another thread")
        try:
            resp, raw = self._exchange(method, path, data, headers)
        finally:
            self._busy.release()
        if resp.status == 204:
            return None
        payload = json.loads(raw) if raw else {}
        if resp.status >= 400:
            kind = RemoteStateError if resp.status in (409, 410, 429) or resp.status >= 500 else RemoteValueError
            raise kind(resp.status, payload if isinstance(payload, dict) else {"message": str(payload)})
        return payload

    def _exchange(self, method, path, data, headers):
        for attempt in (0, 1):
            conn = self._connection()
            try:
                conn.request(method, self.prefix + path, body=data, headers=headers)
                resp = conn.getresponse()
                return resp, resp.read()
            except (http.client.RemoteDisconnected, ConnectionResetError, BrokenPipeError):
                # An idle keep-alive connection the server closed: once more on a new one.
                self.close()
                if attempt:
                    raise
            except BaseException:
                # A timeout or an interrupt mid-call leaves the connection with a request
                # unanswered: the next call starts on a new one.
                self.close()
                raise

    def close(self):
        if self._conn is not None:
            self._conn.close()
            self._conn = None


def _bounds(space):
    return [float(x) for x in space["low"]], [float(x) for x in space["high"]]


def _obs(values):
    """An observation off the wire: the server prints each float32 exactly."""
    return np.asarray(values, dtype=np.float32)


_ARM_VECTORS = {"q": np.float64, "q_dot": np.float64, "q_dot_command": np.float64, "joint_limits": np.bool_}


def _info(info):
    """An info off the wire in the in-process env's types: the arm's vectors as numpy arrays."""
    arm = info.get("arm")
    if arm is not None:
        for k, dtype in _ARM_VECTORS.items():
            arm[k] = np.asarray(arm[k], dtype=dtype)
    return info


def _member_info(info):
    _info(info)
    if "final_obs" in info:
        info["final_obs"] = _obs(info["final_obs"])
        _info(info["final_info"])
    return info


class _Remote:
    """What a session and a batch share: the spaces from the creation answer, and close()."""

    def __init__(self, url, path, body):
        self.client = Client(url)
        created = self.client.request("POST", path, body)
        self.id = created.get("session_id") or created["batch_id"]
        self.spec = created.get("spec")
        # The control period (s): a session's creation answer carries it.
        self.dt = created.get("dt_s")
        self._spec_hash = created["spec_hash"]
        self._obs_bounds = _bounds(created["observation_space"])
        self._action_bounds = [float(x) for x in created["action_space"]["high"]]
        self._path = f"{path}/{self.id}"

    def spec_hash(self):
        return self._spec_hash

    def observation_bounds(self):
        return self._obs_bounds

    def action_bounds(self):
        return self._action_bounds

    def close(self):
        """Deletes the server's session (one that is already gone is fine)."""
        try:
            self.client.request("DELETE", self._path)
        except RemoteError as e:
            if e.status not in (404, 410):
                raise
        finally:
            self.client.close()


class HttpSession(_Remote):
    """One env behind POST /v1/sessions: the calls of the native env, over HTTP."""

    def __init__(self, url, env_id, config):
        super().__init__(url, "/v1/sessions", {"env_id": env_id, **({"config": config} if config else {})})

    def reset(self, seed, options):
        body = {"seed": seed} if seed is not None else {}
        if options:
            body["options"] = options
        r = self.client.request("POST", f"{self._path}/reset", body)
        return _obs(r["obs"]), _info(r["info"])

    def step(self, action):
        r = self.client.request("POST", f"{self._path}/step", {"action": [float(a) for a in action]})
        return _obs(r["obs"]), float(r["reward"]), bool(r["terminated"]), bool(r["truncated"]), _info(r["info"])

    def frame(self):
        """What render draws (GET /v1/sessions/{id}/frame)."""
        return self.client.request("GET", f"{self._path}/frame")


class HttpBatch(_Remote):
    """n envs behind POST /v1/batches: the calls of the native vector env, over HTTP."""

    def __init__(self, url, env_id, n, autoreset_mode, config):
        body = {"env_id": env_id, "n": n, "autoreset_mode": autoreset_mode}
        super().__init__(url, "/v1/batches", {**body, **({"config": config} if config else {})})

    def reset(self, seeds, seed, options, mask):
        body = {}
        if seeds is not None:
            body["seeds"] = seeds
        if seed is not None:
            body["seed"] = seed
        if options:
            body["options"] = options
        if mask is not None:
            body["mask"] = mask
        r = self.client.request("POST", f"{self._path}/reset", body)
        return np.asarray(r["obs"], dtype=np.float32), [None if i is None else _info(i) for i in r["infos"]]

    def step(self, actions):
        r = self.client.request("POST", f"{self._path}/step", {"actions": np.asarray(actions, dtype=np.float64).tolist()})
        infos = [_member_info(i) for i in r["infos"]]
        return np.asarray(r["obs"], dtype=np.float32), r["rewards"], r["terminated"], r["truncated"], infos
