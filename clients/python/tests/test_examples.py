"""The examples run as the README and their docstrings give them."""

import os
import subprocess
import sys

from conftest import ROOT


def run(script, *args):
    path = os.path.join(ROOT, "examples", script)
    out = subprocess.run([sys.executable, path, *args], check=True, capture_output=True, text=True, timeout=300)
    return out.stdout.strip().splitlines()


def test_random_agent():
    lines = run("random_agent.py", "Sphere-FreeCamera-v1", "2")
    assert len(lines) == 2 and all(line.startswith("episode ") and "ended by" in line for line in lines)


def test_servo_baseline_beats_the_random_agent():
    lines = run("servo_baseline.py", "ThreePoints-Arm-v1", "3")
    law = next(line for line in lines if "law" in line)
    rand = next(line for line in lines if "random" in line)
    assert "success 100%" in law and "success   0%" in rand


def test_remote_agent_servoes_the_ball_over_http(server_url):
    lines = run("remote_agent.py", server_url, "2")
    assert lines == [line for line in lines if line.endswith("ended by success")] and len(lines) == 2


def test_the_readme_python_example_runs_as_written():
    text = open(os.path.join(ROOT, "README.md")).read()
    start = text.index("```python\nimport gymnasium\nimport servoarena")
    code = text[start + len("```python\n") : text.index("```", start + 10)]
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True, timeout=300)
    law, random_agent = out.stdout.strip().splitlines()
    assert law.endswith("success True") and not random_agent.endswith("True")
