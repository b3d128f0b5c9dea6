"""The run report: words and units instead of raw keys, captions, colour bars and legends, labelled video
with a poster, what the policy numbers mean; the page check (files without a browser, then headless
Chromium where installed) fails on a broken page and names the element."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from trajbooster.core.config import parse_run_config
from trajbooster.core.pipeline import Pipeline
from trajbooster.core.report import media, page, policy_sections
from trajbooster.core.video import write_mp4

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"
sys.path.insert(0, str(BENCH))  # only while importing the benchmark: its folder holds names like tracking.py
try:
    import _browser
    import report_browser
finally:
    sys.path.remove(str(BENCH))


class _Text(HTMLParser):
    """Text of every heading, table cell and figure caption of a page, by tag."""

    def __init__(self) -> None:
        super().__init__()
        self.items: list[tuple[str, str]] = []
        self._open: list[str] = []

    def handle_starttag(self, tag, attrs):
        if tag in ("h1", "h2", "h3", "th", "td", "figcaption"):
            self._open.append(tag)
            self.items.append((tag, ""))

    def handle_endtag(self, tag):
        if self._open and self._open[-1] == tag:
            self._open.pop()

    def handle_data(self, data):
        if self._open:
            tag, text = self.items[-1]
            self.items[-1] = (tag, text + data)


@pytest.fixture(scope="module")
def toy_report(tmp_path_factory, toy_registry):
    from tests.test_pipeline import toy_config

    run = tmp_path_factory.mktemp("report") / "run"
    pipeline = Pipeline(parse_run_config(toy_config(run), toy_registry), toy_registry)
    summary = pipeline.run(stages=("retarget", "report"))  # no export: the report's content is what is tested
    return Path(summary["paths"]["report"]), summary


def test_headings_and_table_labels_are_words_not_keys(toy_report):
    index, summary = toy_report
    parser = _Text()
    parser.feed(index.read_text())
    headings = [t for tag, t in parser.items if tag in ("h1", "h2", "h3")]
    assert "Episodes" in headings and "Wrist tracking and speed" in headings
    assert not [h for h in headings if "_" in h], headings
    cells = {t.strip() for tag, t in parser.items if tag in ("th", "td")}
    keys = [*summary["episodes"], *summary["tracking"], *summary["throughput"]]
    assert not [k for k in keys if k in cells and "_" in k], "raw summary keys shown as labels"
    assert "Mean wrist position error" in cells and "Episodes selected" in cells
    # a value carries its unit
    err = summary["tracking"]["pos_err_mean_cm"]
    assert any(re.fullmatch(rf"{err:.4g} cm", c) for c in cells)


def test_every_figure_has_a_caption_and_the_files_are_sound(toy_report):
    index, _ = toy_report
    text = index.read_text()
    assert text.count("<figure>") == text.count("<figcaption>") >= 3
    parser = _Text()
    parser.feed(text)
    assert all(len(t) > 60 for tag, t in parser.items if tag == "figcaption")
    assert "<script" not in text and "http" not in text  # self-contained: opens from disk, no network
    assert report_browser.static_problems(index) == []


def _captured(monkeypatch):
    """Figures saved by matplotlib during the test (so their axes can be inspected)."""
    from matplotlib.figure import Figure

    saved = []
    real = Figure.savefig
    monkeypatch.setattr(Figure, "savefig", lambda self, *a, **k: (saved.append(self), real(self, *a, **k))[1])
    return saved


def test_heat_maps_have_a_colour_bar_and_error_bars_a_legend(tmp_path, monkeypatch):
    from trajbooster.core import plots

    saved = _captured(monkeypatch)
    pos = np.random.default_rng(0).normal([0.4, 0.0, 0.9], 0.05, (200, 2, 3))
    plots.zx_heatmaps({"source": pos, "mapped": pos + 0.05}, tmp_path / "hm.png")
    colorbars = [ax for ax in saved[-1].axes if ax.get_label() == "<colorbar>"]
    assert len(colorbars) == 2 and "density" in colorbars[0].get_ylabel()
    recs = [{"episode_id": "a", "status": "ok", "pos_err_mean_cm": 1.0, "rot_err_mean_deg": 2.0},
            {"episode_id": "b", "status": "invalid", "pos_err_mean_cm": 9.0, "rot_err_mean_deg": 5.0}]
    plots.tracking_errors(recs, tmp_path / "te.png")
    legend = saved[-1].axes[0].get_legend()
    assert [t.get_text() for t in legend.get_texts()] == ["valid", "invalid"]


def test_loss_curve_and_policy_bars_have_legends(tmp_path, monkeypatch):
    from trajbooster.core.report.figures import policy_bars
    from trajbooster_gr00t.plots import plot_loss

    saved = _captured(monkeypatch)
    csv = tmp_path / "loss.csv"
    csv.write_text("step,loss,lr\n10,1.0,0.001\n20,0.5,0.0005\n")
    plot_loss(csv, tmp_path / "loss.png")
    texts = [t.get_text() for ax in saved[-1].axes if ax.get_legend() for t in ax.get_legend().get_texts()]
    assert len(texts) == 2 and "loss" in texts[0] and "learning rate" in texts[1]
    policy_bars({"policy (1 sample)": 0.3, "predict the mean action": 0.4}, tmp_path / "bars.png")
    legend = saved[-1].axes[0].get_legend()
    assert [t.get_text() for t in legend.get_texts()] == ["trained policy", "simple predictor (no learning)"]


def test_label_darkens_a_band_and_writes_text_in_it():
    white = np.full((3, 120, 160, 3), 255, np.uint8)
    out = media.label(white, "Source: head camera")
    band = out[:, :8]
    assert band.mean() < 120 and band.max() > 200  # dark band with white text
    assert np.array_equal(out[:, 20:], white[:, 20:]) and np.array_equal(white, np.full_like(white, 255))
    both = media.side_by_side(white, white, "left", "right")
    assert both.shape == (3, 120, 320, 3) and both[:, :8, :160].mean() < 120 and both[:, :8, 160:].mean() < 120


def test_poster_is_a_frame_from_inside_the_clip(tmp_path):
    levels = np.arange(0, 250, 10, dtype=np.uint8)  # frame i is uniformly grey at 10 * i
    frames = np.repeat(levels[:, None, None, None], 32, 1).repeat(32, 2).repeat(3, 3)
    video = write_mp4(tmp_path / "clip.mp4", frames, 25.0)
    poster = media.poster_from_file(video)
    from PIL import Image

    expected = 10 * int(0.4 * (len(levels) - 1))
    assert abs(np.asarray(Image.open(poster)).mean() - expected) < 6
    (tmp_path / "bad.mp4").write_bytes(b"not a video")
    assert media.poster_from_file(tmp_path / "bad.mp4") is None


def test_meaning_compares_the_policy_with_each_simple_predictor():
    ev = {"mse": 0.2, "num_episodes": 4, "mean_baseline_mse": 0.4, "copy_state_mse": 0.1,
          "nearest_neighbour_mse": 0.05, "mse_mean_of_k": 0.15, "eval_samples": 4.0}
    text = " ".join(b if isinstance(b, str) else b.text for b in policy_sections.meaning(ev))
    assert "50 % lower than predicting the mean training action (0.4)" in text
    assert "2.0 times that of copying the current joints" in text and "4.0 times that of the chunk" in text
    verdict = [b for b in policy_sections.meaning(ev) if isinstance(b, page.Note)]
    assert verdict[0].kind == "warn" and "beats predicting the mean action but not the chunk" in verdict[0].text
    best = policy_sections.meaning({**ev, "mse": 0.01})[-1]
    assert best.kind == "info" and "beats every simple predictor" in best.text
    worst = policy_sections.meaning({**ev, "mse": 0.5})[-1]
    assert worst.kind == "warn" and "not beat even predicting the mean" in worst.text


def test_policy_sections_are_titled_in_words(tmp_path):
    from trajbooster.core.report.figures import policy_bars

    png = policy_bars({"policy (1 sample)": 0.3, "predict the mean action": 0.4}, tmp_path / "loss.png")
    out = tmp_path / "report"
    out.mkdir()
    policy = {"ppt": {"steps": 3, "final_loss": 0.5, "cache_mib": 1.5, "artifacts": {"loss_png": str(png)}},
              "post_train": {"steps": 2, "final_loss": 0.4, "artifacts": {"loss_png": str(png)}}}
    sections = policy_sections.training_sections(policy, out)
    ev = policy_sections.evaluation_section({"mse": 0.3, "mean_baseline_mse": 0.4, "mse/left_arm": 0.2,
                                             "mae_physical/left_arm": 0.1, "num_episodes": 2}, out)
    titles = [s.title for s in [*sections, ev]] + [b.title for s in [*sections, ev] for b in s.blocks
                                                   if isinstance(b, page.Figure)]
    assert len(titles) == 6 and not [t for t in titles if "_" in t], titles
    assert ["Left arm", "0.2", "0.1 rad"] in next(b for b in ev.blocks if isinstance(b, page.Table)).rows


def _page(folder: Path) -> Path:
    """A small report page (real figure, real video with a poster) built with the report's own page writer."""
    from trajbooster.core.report.figures import policy_bars

    folder.mkdir(parents=True)
    fig = policy_bars({"policy (1 sample)": 0.3, "predict the mean action": 0.4}, folder / "bars.png")
    frames = (np.random.default_rng(0).random((30, 64, 96, 3)) * 255).astype(np.uint8)
    video = write_mp4(folder / "clip.mp4", frames, 15.0)
    poster = media.write_poster(frames, folder / "clip_poster.png")
    sections = [page.Section("A figure and a video", [
        page.Figure(fig, "Bars", "How to read the bars: shorter is better, and so on, for the test."),
        page.Video(video, poster, "Clip", "A clip with a poster frame, for the test of the page check.")])]
    index = folder / "index.html"
    index.write_text(page.to_html("Test page", "sub", [("1", "tile")], sections))
    return index


def _break(index: Path) -> None:
    (index.parent / "bars.png").unlink()
    (index.parent / "clip.mp4").write_bytes((index.parent / "clip.mp4").read_bytes()[:600])


def test_file_check_names_a_missing_image_and_a_corrupt_video(tmp_path):
    index = _page(tmp_path / "page")
    assert report_browser.static_problems(index) == []
    _break(index)
    found = report_browser.static_problems(index)
    assert len(found) == 2 and "bars.png" in found[0] and "missing" in found[0]
    assert "clip.mp4" in found[1] and "cannot be decoded" in found[1]


@pytest.mark.skipif(_browser.find_chromium() is None, reason="no Chromium installed (the browser check skips)")
def test_headless_chromium_passes_a_sound_page_and_fails_a_broken_one(tmp_path):
    index = _page(tmp_path / "page")
    cmd = [sys.executable, str(BENCH / "report_browser.py"), "--screenshot", str(tmp_path / "shot.png"),
           "--out", str(tmp_path / "res.json"), "--timeout", "10", "--settle", "0"]
    ok = subprocess.run([*cmd, str(index)], capture_output=True, text=True, timeout=120)
    assert ok.returncode == 0, ok.stderr
    assert (tmp_path / "shot.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    broken = tmp_path / "broken"
    shutil.copytree(index.parent, broken)
    _break(broken / "index.html")
    (broken / "clip_poster.png").unlink()
    res = subprocess.run([*cmd, str(broken / "index.html")], capture_output=True, text=True, timeout=120)
    assert res.returncode == 1
    browser_lines = [line for line in res.stderr.splitlines() if line.startswith("BROKEN: ")]
    assert any("bars.png" in line and "did not load" in line for line in browser_lines), res.stderr
    assert any("clip.mp4" in line and "cannot play" in line for line in browser_lines), res.stderr
    assert any("clip_poster.png" in line and "poster" in line for line in browser_lines), res.stderr
