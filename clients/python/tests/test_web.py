"""The leaderboard page in a real browser: headless Chromium (Debian's package) loads the page
the server serves, which fetches the leaderboard and a run through the JSON API and draws them;
the DOM after its scripts ran is checked, and screenshots are saved in target/web-screenshots."""

import json
import os
import pathlib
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
ROOT_PATH = pathlib.Path(ROOT)
ENV = "ThreePoints-FreeCamera-v1"
V2 = "ThreePoints-FreeCamera-v2"
TIERS = ("Wide", "Roll", "Perturbed")
RUN_ROW = r'<tr class="run" data-run-id="(\d+)" data-controller="([^"]+)"[^>]*>'
ENVELOPE_LAWS = ("s_pp/mean/lambda=32", "pbvs")


@pytest.fixture(scope="module")
def board(tmp_path_factory):
    """A server on a database with four baseline runs (zero among them), and s_sp's on the
    family's tiers too, with the papers' gain and with each tier's own tuned adaptive gain."""
    db = str(tmp_path_factory.mktemp("web") / "servoarena.db")
    runs = [(ENV, law) for law in ("s_sp", "s_pp", "pbvs", "zero")]
    tuned = json.loads((ROOT_PATH / "env" / "tuned-gains.json").read_text())["gains"]
    for env_id in [ENV] + [f"ThreePoints-FreeCamera-{tier}-v1" for tier in TIERS]:
        gain = ",".join(f"{x:g}" for x in tuned[env_id]["s_sp"]["adaptive"]["gain"])
        runs += [(env_id, f"s_sp/adaptive={gain}")] + ([(env_id, "s_sp")] if env_id != ENV else [])
    runs += [(V2, "s_sp"), (V2, "zero")]
    for env_id, law in runs:
        subprocess.run([BINARY, "eval", "--env", env_id, "--controller", law, "--episodes", "6", "--db", db],
                       check=True, capture_output=True)
    # Envelopes after the suites, so that the suites keep run ids 1, 2, ...
    for law in ENVELOPE_LAWS:
        subprocess.run([BINARY, "envelope", "--family", "ThreePoints-FreeCamera", "--controller", law, "--axis",
                        "latency", "--axis", "pixel_noise", "--episodes", "6", "--db", db], check=True,
                       capture_output=True)
    proc = subprocess.Popen([BINARY, "serve", "--bind", "127.0.0.1:0", "--db", db], stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL, text=True)
    url = proc.stdout.readline().strip().rsplit(" ", 1)[-1]
    yield url
    proc.terminate()
    proc.wait(timeout=10)


def browse(url, tmp_path, screenshot=None, width=1400):
    assert CHROMIUM, "Chromium is missing: the test command installs Debian's chromium package"
    profile = tmp_path / "profile"
    common = [CHROMIUM, *FLAGS, f"--user-data-dir={profile}", f"--window-size={width},1100"]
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
        assert int.from_bytes(png[16:20], "big") == width and len(png) > 20_000, "a drawn page"
    return dom.stdout


def test_the_leaderboard_page_lists_the_baseline_runs(board, tmp_path):
    dom = browse(f"{board}/#env={ENV}", tmp_path, "leaderboard.png")
    assert 'id="error"></p>' in dom, "no error shown"
    rows = re.findall(RUN_ROW, dom)
    assert sorted(c for _, c in rows if "=" not in c) == ["pbvs", "s_pp", "s_sp", "zero"], dom[:3000]
    assert f"Leaderboard: {ENV}" in dom
    assert "1.00 [0.61, 1.00]" in dom, "success rates with their Wilson intervals"
    # pbvs reads the true pose: it is listed apart, as the oracle, not ranked.
    oracles = dom[dom.index('id="oracles"'):]
    assert [c for _, c in re.findall(RUN_ROW, oracles)] == ["pbvs"]
    assert "oracle (true pose)" in oracles


def test_the_family_table_scores_a_controller_with_a_run_on_every_tier(board, tmp_path):
    dom = browse(f"{board}/#env={ENV}", tmp_path, "family.png")
    assert "Family: ThreePoints-FreeCamera (4 tiers)" in dom
    family = dom[dom.index('id="family"'):]
    # s_sp ran on every tier, with the papers' gain and with each tier's tuned one: two rows,
    # the tuned runs one entry though every tier's gain differs, best score first.
    assert sorted(re.findall(r'<tr data-controller="([^"]+)"', family)) == ["s_sp", "s_sp/adaptive=tuned"], family[:2000]
    assert "s_sp · current L · tuned adaptive λ" in family and 'title="s_sp/adaptive=tuned"' in family
    for tier in ("base", "Wide", "Roll", "Perturbed"):
        assert re.search(f"<th[^>]*>{tier}</th>", family), tier
    # The page shows the score and interval the API computes.
    with urllib.request.urlopen(f"{board}/v1/families?family=ThreePoints-FreeCamera") as r:
        public = next(b for b in json.load(r) if b["suite"] == "public")
    scores = [e["score"] for e in public["entries"]]
    assert scores == sorted(scores, reverse=True)
    assert re.findall(r'<tr data-controller="([^"]+)"', family) == [e["controller"] for e in public["entries"]]
    for e in public["entries"]:
        shown = f"<td>{e['score']:.2f} [{e['score_ci']['low']:.2f}, {e['score_ci']['high']:.2f}]</td>"
        assert shown in family, (shown, family[:2000])


def test_a_v2_board_shows_the_stabilization_time_and_steady_state_error(board, tmp_path):
    dom = browse(f"{board}/#env={V2}", tmp_path, "leaderboard-v2.png")
    assert 'id="error"></p>' in dom, "no error shown"
    table = dom[dom.index('id="leaderboard"'):dom.index('id="oracle-view"')]
    assert "stabilization (s) [95% CI]" in table and "steady-state error" in table
    assert "IQM steps" not in table, "v2 states its ordering in time"
    with urllib.request.urlopen(f"{board}/v1/leaderboard?env_id={V2}") as r:
        runs = {run["controller"]: run["aggregate"] for run in json.load(r)["runs"]}
    law = runs["s_sp"]
    i = law["iqm_stabilization_s_ci"]
    assert f"{law['iqm_stabilization_s']:.2f} [{i['low']:.2f}, {i['high']:.2f}]" in table
    assert f"{law['mean_steady_position_error'] * 1000:.2f} mm" in table
    # zero never settles: it has no stabilization time to show.
    assert "iqm_stabilization_s" not in runs["zero"]


def test_the_leaderboard_sorts_by_a_column(board, tmp_path):
    def order(sort):
        dom = browse(f"{board}/#env={ENV}&sort={sort}", tmp_path)
        return [c for _, c in re.findall(RUN_ROW, dom) if "=" not in c]

    # Runs 1, 2, 3, 4 are s_sp, s_pp, pbvs, zero; their mean paths order them s_pp > s_sp > zero (0).
    # The oracle's table (pbvs) comes after the ranked one.
    assert order("run") == ["s_sp", "s_pp", "zero", "pbvs"]
    assert order("-path") == ["s_pp", "s_sp", "zero", "pbvs"]


def test_a_run_page_shows_its_episodes_and_figures(board, tmp_path):
    dom = browse(f"{board}/#run=1", tmp_path, "run.png")
    assert f"Run 1: s_sp on {ENV} (public suite)" in dom
    figures = re.findall(r'<img class="figure" alt="[^"]+" src="(/v1/runs/1/episodes/0/\w+\.png)"', dom)
    assert sorted(figures) == [f"/v1/runs/1/episodes/0/{f}.png" for f in ("error", "trajectory", "velocity")], dom[-4000:]
    assert dom.count("<tr class=\"run\"") == 6, "one row per episode"
    assert '"kind": "law"' in dom, "the controller config"


def test_a_base_id_shows_its_envelopes_a_column_per_axis_with_plots(board, tmp_path):
    dom = browse(f"{board}/#env={V2}", tmp_path, "envelopes.png")
    assert 'id="error"></p>' in dom, "no error shown"
    with urllib.request.urlopen(f"{board}/v1/envelopes/{V2}") as r:
        api = json.load(r)
    table = dom[dom.index('id="envelopes"'):dom.index('id="envelope-note"')]
    assert re.findall(r"<th[^>]*>([a-z_]+) \(", table) == ["latency", "pixel_noise"]
    assert sorted(re.findall(r'<tr class="run" data-controller="([^"]+)"', table)) == sorted(ENVELOPE_LAWS)
    for e in api["entries"]:
        for v in e["envelopes"]:
            assert f">{v['label']}</td>" in table, (v["label"], table[:3000])
    # lambda dt = 1.28 is past the bound of delayed proportional control at one period late.
    law = next(e for e in api["entries"] if e["controller"] == "s_pp/mean/lambda=32")
    assert next(v for v in law["envelopes"] if v["axis"] == "latency")["reach"]["largest"] == 0.0
    plots = re.findall(rf'<img alt="success against (\w+)" src="(/v1/envelopes/{V2}/\w+\.png)"', dom)
    assert [a for a, _ in plots] == ["latency", "pixel_noise"]
    for _, src in plots:
        with urllib.request.urlopen(board + src) as r:
            png = r.read()
        assert png[:8] == b"\x89PNG\r\n\x1a\n" and int.from_bytes(png[16:20], "big") == 640


def test_an_envelope_run_page_names_its_point_and_plots_its_axis(board, tmp_path):
    with urllib.request.urlopen(f"{board}/v1/envelopes/{V2}") as r:
        law = next(e for e in json.load(r)["entries"] if e["controller"] == "s_pp/mean/lambda=32")
    run_id = law["run_ids"]["latency=2"]
    dom = browse(f"{board}/#run={run_id}", tmp_path, "envelope-run.png")
    assert f"Run {run_id}: s_pp/mean/lambda=32 on {V2} at envelope point latency=2 (public suite)" in dom
    src = re.search(r'<img id="envelope-figure" alt="[^"]+" src="([^"]+)"', dom).group(1)
    assert src == f"/v1/envelopes/{V2}/latency.png?controller=s_pp%2Fmean%2Flambda%3D32"
    # The point's episodes replay on the point's spec, to the stored steps.
    with urllib.request.urlopen(f"{board}/v1/runs/{run_id}/episodes/0") as r:
        replay = json.load(r)
    with urllib.request.urlopen(f"{board}/v1/runs/{run_id}") as r:
        episode = json.load(r)["episodes"][0]
    assert replay["steps"][-1]["k"] == episode["steps"]


def expected_ranks(runs):
    """The page's rule, written again: one more than the runs the data tell apart as better."""
    def above(x, y):
        return x is not None and y is not None and x["low"] > y["high"]

    def beats(j, i):
        a, b = j["aggregate"], i["aggregate"]
        if above(a["success_rate_ci"], b["success_rate_ci"]):
            return True
        if above(b["success_rate_ci"], a["success_rate_ci"]):
            return False
        return above(b["iqm_steps_ci"], a["iqm_steps_ci"])

    return {i["run_id"]: 1 + sum(beats(j, i) for j in runs if j is not i) for i in runs}


def test_the_board_ranks_runs_marks_ties_and_fits_1280_pixels(board, tmp_path):
    dom = browse(f"{board}/#env={ENV}", tmp_path, "leaderboard-1280.png", width=1280)
    table = dom[dom.index('id="leaderboard"'):dom.index('id="oracle-view"')]
    rows = re.findall(r'data-run-id="(\d+)" data-controller="([^"]+)" data-rank="(\d+)" data-tied="(true|false)"', table)
    with urllib.request.urlopen(f"{board}/v1/leaderboard?env_id={ENV}&limit=500") as r:
        runs = [run for run in json.load(r)["runs"] if not run["oracle"]]
    expected = expected_ranks(runs)
    shown = {int(run_id): int(rank) for run_id, _, rank, _ in rows}
    assert shown == expected, (shown, expected)
    # Sorted by rank; zero, which succeeds on none, is beaten by every law and alone at the bottom.
    assert [int(r) for _, _, r, _ in rows] == sorted(expected.values())
    assert rows[-1][1] == "zero" and rows[-1][3] == "false" and int(rows[-1][2]) == len(rows)
    # Every law converges on all six episodes: their success intervals overlap, and rows that
    # share a rank show it as tied.
    counts = {}
    for _, _, rank, _ in rows:
        counts[rank] = counts.get(rank, 0) + 1
    for _, _, rank, tied in rows:
        assert tied == ("true" if counts[rank] > 1 else "false")
        assert (f">={rank}</td>" in table) == (counts[rank] > 1)
    # Names read in words, the machine name in the tooltip.
    assert 'title="s_pp (spec ' in table and ">s_pp · current L · λ = 0.5</td>" in table
    # Nothing overflows at 1280 px: the right margin of the screenshot shows the page's
    # background, never a table's white or its header's grey.
    from PIL import Image

    image = Image.open(os.path.join(SHOTS, "leaderboard-1280.png")).convert("RGB")
    assert image.size[0] == 1280
    edge = {image.getpixel((x, y)) for x in range(1280 - 12, 1280) for y in range(60, image.size[1])}
    assert not edge & {(255, 255, 255), (0xEE, 0xF0, 0xF4)}, edge
