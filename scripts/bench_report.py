#!/usr/bin/env python3
"""Writes a benchmark's figures to its file under docs/benchmarks/, with what they were measured on.

Every file starts with the same header: the date (UTC), the git commit (short hash, "+dirty" when
tracked files outside docs/benchmarks/ differ from it), the machine (cores, CPU model, memory,
kernel), what else the machine did during the run (steal and other processes' CPU, from
/proc/stat) and the command. The figures follow as tables. A file is rewritten whole by each run.

Used as a module by bench_arm.py and bench_python.py, and as a command for the two benchmarks of
the binary whose output needs no peer (scripts/bench.sh, scripts/bench-http.sh):

    bench_report.py bench|bench-http --bin PATH --out FILE --command TEXT -- [its arguments]

It runs the subcommand, passes its standard output through unchanged, and writes FILE (nothing
when FILE is empty), naming TEXT as the command that regenerates it.
"""

import argparse
import datetime
import json
import os
import pathlib
import platform
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent


def _read(path):
    try:
        return pathlib.Path(path).read_text()
    except OSError:
        return ""


def machine():
    """Cores, CPU model, memory and kernel of this machine, as one line."""
    model = next((line.split(":", 1)[1].strip() for line in _read("/proc/cpuinfo").splitlines()
                  if line.startswith("model name")), platform.processor() or "unknown CPU")
    kib = next((int(line.split()[1]) for line in _read("/proc/meminfo").splitlines()
                if line.startswith("MemTotal:")), None)
    memory = f"{kib / 2**20:.1f} GiB" if kib else "unknown memory"
    return f"{os.cpu_count()} cores, {model}, {memory}, {platform.system()} {platform.release()}"


def commit():
    """The short hash of HEAD, with "+dirty" when tracked files other than docs/benchmarks/ differ
    from it (a benchmark's own output does not make the code it measured another)."""
    def git(*args):
        return subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, text=True,
                              check=True).stdout.strip()
    try:
        head = git("rev-parse", "--short", "HEAD")
        dirty = git("status", "--porcelain", "--untracked-files=no", "--", ".",
                    ":(exclude)docs/benchmarks")
    except (OSError, subprocess.CalledProcessError):
        return "unknown (not a git checkout)"
    return head + ("+dirty" if dirty else "")


def _ticks():
    """(steal, busy, total) clock ticks of all CPUs since boot (None without /proc/stat), and
    this process's and its waited-for children's own."""
    times = os.times()
    own = (times.user + times.system + times.children_user + times.children_system) \
        * os.sysconf("SC_CLK_TCK")
    try:
        t = [int(x) for x in _read("/proc/stat").splitlines()[0].split()[1:]]
    except (IndexError, ValueError):
        return None, own
    idle = t[3] + t[4]  # idle, iowait
    steal = t[7] if len(t) > 7 else 0
    return (steal, sum(t[:8]) - idle - steal, sum(t[:8])), own


class Load:
    """What else the machine did between `Load()` and `.line()`, in % of all its CPUs' time:
    steal (the hypervisor giving the cores to others) and the work of processes other than this
    one and the children it waited for. Either can slow the figures; none can be corrected for."""

    def __init__(self):
        self.start = _ticks()

    def values(self):
        (before, own0), (after, own1) = self.start, _ticks()
        if before is None or after is None:
            return None
        steal, busy, total = (b - a for a, b in zip(before, after))
        total = max(total, 1)
        return {
            "steal_pct": round(100 * steal / total, 1),
            "other_processes_pct": round(max(100 * (busy - (own1 - own0)) / total, 0.0), 1),
        }

    def line(self):
        v = self.values()
        if v is None:
            return "not measured (no /proc/stat)"
        return (f"steal {v['steal_pct']}%, other processes {v['other_processes_pct']}% of all "
                "CPUs' time")


def table(header, rows):
    """A Markdown table."""
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(out)


def write(path, title, about, command, load, sections):
    """Writes the file: `about` (what is measured and how), the header, then `sections`, a list of
    (heading, Markdown) pairs. `load` is a Load started when the run started."""
    if not path:
        return
    date = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    parts = [
        f"# {title}",
        about.strip(),
        "\n".join([
            f"- date: {date}",
            f"- commit: {commit()}",
            f"- machine: {machine()}",
            f"- load during the run: {load.line()}",
            f"- command: `{command.strip()}`",
        ]),
    ]
    parts += [f"## {heading}\n\n{body.strip()}" for heading, body in sections]
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n\n".join(parts) + "\n")
    print(f"wrote {path}", file=sys.stderr)


def run(command):
    """Runs `command`, passing its standard output through line by line; returns the lines."""
    lines = []
    with subprocess.Popen(command, stdout=subprocess.PIPE, text=True) as p:
        for line in p.stdout:
            sys.stdout.write(line)
            sys.stdout.flush()
            lines.append(line.rstrip("\n"))
    if p.returncode != 0:
        sys.exit(f"error: {' '.join(command)} exited with {p.returncode}")
    return lines


def json_lines(lines):
    out = []
    for line in lines:
        try:
            row = json.loads(line)
        except ValueError:
            continue
        if isinstance(row, dict):
            out.append(row)
    return out


def fmt(x, digits=0):
    return f"{x:,.{digits}f}"


BENCH_ABOUT = """
`servoarena-bench bench`: for every feature set, on its natural target, the mean time of one feature +
interaction-matrix evaluation (s and L from an image) and of one full free-camera step under the
law (image formation, features, L, law, saturation, exp-map integration), run through the one
episode loop episode after episode from the case's start, the resets timed and spread over the
steps; each the best of three rounds of at least the given number of calls on one thread, on the
`published` build (fat LTO). Written by `scripts/bench.sh` on each run.
"""


def bench_sections(lines):
    rows = []
    for line in lines[1:]:
        parts = line.rsplit(None, 2)
        if len(parts) == 3:
            rows.append([parts[0].strip(), parts[1], parts[2]])
    return [("Figures", table(["feature set", "s, L (ns)", "law step (ns)"], rows))]


HTTP_ABOUT = """
`servoarena-bench bench-http`: the server started in-process on a loopback port, and clients on one
keep-alive connection each: round trips per second of the echo endpoint (HTTP and JSON only, the
floor) and of ThreePoints-FreeCamera-v1 steps, from a Rust client (ureq) and from Python's
http.client, echo and step alternating so that the machine's drift hits both alike; a scored
evaluation's steps beside plain session steps; a batch of 64 ThreePoints-FreeCamera-v1 envs over
one connection; and the resident memory of the server process with 1,000 idle ThreePoints-Arm-v1 sessions, each reset once. Written by
`scripts/bench-http.sh` on each run.
"""


def http_sections(lines):
    rows = []
    for r in json_lines(lines):
        if "round_trips_per_s" in r:
            extra = []
            if "overhead_over_echo" in r:
                extra.append(f"{100 * r['overhead_over_echo']:.0f}% over the echo")
            if "overhead_over_session_step" in r:
                extra.append(f"plain session step {fmt(r['session_step_round_trips_per_s'])}/s, "
                             f"{100 * r['overhead_over_session_step']:.1f}% over it")
            rows.append([r["client"], r["endpoint"], f"{fmt(r['round_trips_per_s'])} round trips/s",
                         "; ".join(extra)])
        elif "env_steps_per_s" in r:
            rows.append([r["client"], r["endpoint"], f"{fmt(r['env_steps_per_s'])} env steps/s", ""])
        elif "sessions" in r:
            rows.append(["", f"{r['sessions']} idle {r['env']} sessions",
                         f"{r['rss_mib']:.0f} MiB resident",
                         f"{r['rss_added_mib']:.0f} MiB added by the sessions"])
    return [("Figures", table(["client", "what", "rate", "beside it"], rows))]


KINDS = {
    "bench": ("`servoarena-bench bench`", BENCH_ABOUT, bench_sections),
    "bench-http": ("`servoarena-bench bench-http`", HTTP_ABOUT, http_sections),
}


def main():
    p = argparse.ArgumentParser(description="Runs a servoarena benchmark and writes its file.")
    p.add_argument("kind", choices=sorted(KINDS))
    p.add_argument("--bin", required=True, help="the servoarena-bench binary")
    p.add_argument("--out", default="", help="the file to write (nothing when empty)")
    p.add_argument("--command", default="", help="the command to name in the file")
    argv = sys.argv[1:]
    cut = argv.index("--") if "--" in argv else len(argv)
    a, args = p.parse_args(argv[:cut]), argv[cut + 1:]
    title, about, sections = KINDS[a.kind]
    load = Load()
    lines = run([a.bin, a.kind, *args])
    shown = a.command or " ".join(["servoarena-bench", a.kind, *args])
    write(a.out, title, about, shown, load, sections(lines))


if __name__ == "__main__":
    main()
