"""The leaderboard page in a real browser: headless Chromium (Debian's package) loads the page
the server serves, which fetches the leaderboard and a run through the JSON API and draws them;
the DOM after its scripts ran is checked, and screenshots are saved in target/web-screenshots."""

import json
import os
import re
import shutil
import subprocess
import urllib.request

import pytest

from conftest import BINARY, ROOT

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--hide-scrollbars",
    # Time runs until the page's fetches and images are done (up to this many ms).
    "--virtual-time-budget=20000",
]
SHOTS = os.path.join(ROOT, "target", "web-screenshots")
ENV = "ThreePoints-FreeCamera-v1"


@pytest.fixture(scope="module")
def board(tmp_path_factory):
    """A server on a database with three baseline runs, and s_sp's on the family's tiers too."""
    db = str(tmp_path_factory.mktemp("web") / "servoarena.db")
    runs = [(ENV, law) for law in ("s_sp", "s_pp", "pbvs")]
    runs += [(f"ThreePoints-FreeCamera-{tier}-v1", "s_sp") for tier in ("Wide", "Roll", "Perturbed")]
    for env_id, law in runs:
        subprocess.run([BINARY, "eval", "--env", env_id, "--controller", law, "--episodes", "6", "--db", db],
                       check=True, capture_output=True)
    proc = subprocess.Popen([BINARY, "serve", "--bind", "127.0.0.1:0", "--db", db], stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL, text=True)
    url = proc.stdout.readline().strip().rsplit(" ", 1)[-1]
    yield url
    proc.terminate()
    proc.wait(timeout=10)


def browse(url, tmp_path, screenshot=None):
    assert CHROMIUM, "Chromium is missing: the test command installs Debian's chromium package"
    profile = tmp_path / "profile"
    common = [CHROMIUM, *FLAGS, f"--user-data-dir={profile}", "--window-size=1400,1100"]
    dom = subprocess.run([*common, "--dump-dom", url], capture_output=True, text=True, timeout=180)
    assert dom.returncode == 0, dom.stderr[-2000:]
    if screenshot:
        os.makedirs(SHOTS, exist_ok=True)
        path = os.path.join(SHOTS, screenshot)
        shot = subprocess.run([*common, f"--screenshot={path}", url], capture_output=True, text=True, timeout=180)
        assert shot.returncode == 0, shot.stderr[-2000:]
        with open(path, "rb") as f:
            png = f.read()
        assert png[:8] == b"\x89PNG\r\n\x1a\n"
        assert int.from_bytes(png[16:20], "big") == 1400 and len(png) > 20_000, "a drawn page"
    return dom.stdout


def test_the_leaderboard_page_lists_the_baseline_runs(board, tmp_path):
    dom = browse(f"{board}/#env={ENV}", tmp_path, "leaderboard.png")
    assert 'id="error"></p>' in dom, "no error shown"
    rows = re.findall(r'<tr class="run" data-run-id="(\d+)" data-controller="([^"]+)">', dom)
    assert sorted(c for _, c in rows) == ["pbvs", "s_pp", "s_sp"], dom[:3000]
    assert f"Leaderboard: {ENV}" in dom
    assert "1.00 [0.61, 1.00]" in dom, "success rates with their Wilson intervals"
    # pbvs reads the true pose: it is listed apart, as the oracle, not ranked.
    oracles = dom[dom.index('id="oracles"'):]
    assert re.findall(r'<tr class="run" data-run-id="\d+" data-controller="([^"]+)">', oracles) == ["pbvs"]
    assert "oracle (true pose)" in oracles


def test_the_family_table_scores_a_controller_with_a_run_on_every_tier(board, tmp_path):
    dom = browse(f"{board}/#env={ENV}", tmp_path, "family.png")
    assert "Family: ThreePoints-FreeCamera (4 tiers)" in dom
    family = dom[dom.index('id="family"'):]
    # Only s_sp ran on every tier: one row, public suite, its score beside its four tiers.
    assert re.findall(r'<tr data-controller="([^"]+)">', family) == ["s_sp"], family[:2000]
    for tier in ("base", "Wide", "Roll", "Perturbed"):
        assert re.search(f"<th[^>]*>{tier}</th>", family), tier
    # The page shows the score and interval the API computes.
    with urllib.request.urlopen(f"{board}/v1/families?family=ThreePoints-FreeCamera") as r:
        public = next(b for b in json.load(r) if b["suite"] == "public")
    e = public["entries"][0]
    shown = f"<td>{e['score']:.2f} [{e['score_ci']['low']:.2f}, {e['score_ci']['high']:.2f}]</td>"
    assert shown in family, (shown, family[:2000])


def test_the_leaderboard_sorts_by_a_column(board, tmp_path):
    def order(sort):
        dom = browse(f"{board}/#env={ENV}&sort={sort}", tmp_path)
        return [c for c in re.findall(r'<tr class="run" data-run-id="\d+" data-controller="([^"]+)">', dom)]

    # Runs 1, 2, 3 are s_sp, s_pp, pbvs; their mean paths order them s_pp > s_sp > pbvs.
    # The oracle's table (pbvs) comes after the ranked one.
    assert order("controller") == ["s_pp", "s_sp", "pbvs"]
    assert order("run") == ["s_sp", "s_pp", "pbvs"]
    assert order("-path") == ["s_pp", "s_sp", "pbvs"]


def test_a_run_page_shows_its_episodes_and_figures(board, tmp_path):
    dom = browse(f"{board}/#run=1", tmp_path, "run.png")
    assert f"Run 1: s_sp on {ENV} (public suite)" in dom
    figures = re.findall(r'<img class="figure" alt="[^"]+" src="(/v1/runs/1/episodes/0/\w+\.png)"', dom)
    assert sorted(figures) == [f"/v1/runs/1/episodes/0/{f}.png" for f in ("error", "trajectory", "velocity")], dom[-4000:]
    assert dom.count("<tr class=\"run\"") == 6, "one row per episode"
    assert '"kind": "law"' in dom, "the controller config"
