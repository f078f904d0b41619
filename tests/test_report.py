"""The HTML report: embedded images, escaping, refusals, Markdown tables; and the page as a browser shows it
(a headless Chromium screenshot, where Chromium is installed)."""

from __future__ import annotations

import base64
import io
import re
import shutil
import subprocess

import numpy as np
import pytest
from PIL import Image

from kiterunner.errors import ConfigError
from kiterunner.evaluation.report import ReportSection, markdown_table_to_rows, write_report
from kiterunner.evaluation.tables import summarise, table1_markdown

PNG_COLOUR, GIF_COLOUR = (255, 0, 200), (0, 200, 200)
BLOCK = (400, 300)


@pytest.fixture
def images(tmp_path):
    """A solid PNG and a two-frame solid GIF of distinct colours, BLOCK px."""
    png = tmp_path / "block.png"
    Image.new("RGB", BLOCK, PNG_COLOUR).save(png)
    gif = tmp_path / "block.gif"
    frames = [Image.new("RGB", BLOCK, GIF_COLOUR), Image.new("RGB", BLOCK, GIF_COLOUR[:2] + (201,))]
    frames[0].save(gif, save_all=True, append_images=frames[1:], duration=200, loop=0)
    return png, gif


def report(path, images) -> str:
    png, gif = images
    section = ReportSection("Drive <1>", paragraphs=["IC < 2 & PE > 1", "<script>alert('x')</script>"],
                            tables=[(["Method", "IC"], [["<b>Ours</b>", "1.0 ± 0.5"]])],
                            images=[(png, 'the "map"'), (gif, "the drive")],
                            metrics={"success": "3/4", "<dt>": "a & b"})
    write_report(path, "Runs & <results>", [section, ReportSection("Empty")], subtitle="seed <0>")
    return path.read_text(encoding="utf-8")


def test_images_are_embedded_and_decode(tmp_path, images):
    page = report(tmp_path / "report.html", images)
    uris = re.findall(r'<img src="data:(image/\w+);base64,([^"]+)"', page)
    assert [mime for mime, _ in uris] == ["image/png", "image/gif"]
    for (_, data), original in zip(uris, images):
        raw = base64.b64decode(data, validate=True)
        assert raw == original.read_bytes()
        with Image.open(io.BytesIO(raw)) as im:
            assert im.size == BLOCK
    assert page.count("<img ") == 2 and "file:" not in page and "http" not in page  # nothing outside the file
    assert "max-width: 100%" in page and page.startswith("<!DOCTYPE html>")


def test_text_is_escaped(tmp_path, images):
    page = report(tmp_path / "report.html", images)
    body = page.split("</style>", 1)[1]
    assert "<script>" not in body and "<b>" not in body and "<results>" not in body
    for text in ("Runs &amp; &lt;results&gt;", "seed &lt;0&gt;", "Drive &lt;1&gt;", "IC &lt; 2 &amp; PE &gt; 1",
                 "&lt;script&gt;alert(&#x27;x&#x27;)&lt;/script&gt;", "<td>&lt;b&gt;Ours&lt;/b&gt;</td>",
                 "<dt>&lt;dt&gt;</dt><dd>a &amp; b</dd>", 'alt="the &quot;map&quot;"', "<h2>Empty</h2>"):
        assert text in body, text


def test_missing_or_foreign_image_refused(tmp_path, images):
    out = tmp_path / "report.html"
    with pytest.raises(ConfigError, match="nowhere.png"):
        write_report(out, "t", [ReportSection("s", images=[(images[0], "ok"), (tmp_path / "nowhere.png", "x")])])
    (tmp_path / "notes.txt").write_text("hi")
    with pytest.raises(ConfigError, match="notes.txt"):
        write_report(out, "t", [ReportSection("s", images=[(tmp_path / "notes.txt", "x")])])
    assert not out.exists()


def test_markdown_table_rows():
    records = [{"method": "kiterunner", "kind": "structured", "park_seed": 1, "task": t, "trial": 0, "status": "ok",
                "success": True, "pe": 1.1, "compute_ms_per_cycle": 40.0, "interventions": t,
                "collisions": 0, "execution_time_s": 100.0 + t, "spl": 0.8} for t in range(3)]
    header, rows = markdown_table_to_rows(table1_markdown(summarise(records)))
    assert header[:3] == ["Method", "Structured IC", "Structured PE"]
    assert rows == [["Ours(LP+GP)", "1.00 ± 1.00", "1.10 ± 0.00", "101.0 ± 1.0", "100", "0.80"]]
    with pytest.raises(ConfigError, match="pipe table"):
        markdown_table_to_rows("just text")
    with pytest.raises(ConfigError, match="row 1 has 1 cells"):
        markdown_table_to_rows("| a | b |\n| --- | --- |\n| 1 |\n")


def _chromium() -> str | None:
    return next(filter(None, map(shutil.which, ("chromium", "chromium-browser", "google-chrome"))), None)


@pytest.mark.skipif(_chromium() is None, reason="Debian's chromium package is not installed "
                                                "(apt-get install -y chromium); no browser to look at the report")
def test_report_as_a_browser_shows_it(tmp_path, images):
    """Every picture of the page is drawn: the solid blocks' colours cover their areas in a screenshot."""
    page = tmp_path / "report.html"
    report(page, images)
    shot = tmp_path / "shot.png"
    subprocess.run([_chromium(), "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
                    f"--user-data-dir={tmp_path / 'profile'}", f"--screenshot={shot}", "--window-size=1200,2000",
                    page.as_uri()], check=True, capture_output=True, timeout=60)
    with Image.open(shot) as im:
        pixels = np.asarray(im.convert("RGB")).astype(int)
    assert pixels.shape == (2000, 1200, 3)
    for colour in (PNG_COLOUR, GIF_COLOUR):
        covered = (np.abs(pixels - colour).max(axis=-1) <= 6).sum()
        assert covered >= 0.9 * BLOCK[0] * BLOCK[1], (colour, covered)


def test_large_pictures_are_shrunk_to_the_page_in_the_report(tmp_path):
    from kiterunner.evaluation.report import MAX_IMAGE_PX

    big = tmp_path / "big.png"
    Image.fromarray(np.full((300, 2400, 3), 90, np.uint8)).save(big)
    out = write_report(tmp_path / "r.html", "t", [ReportSection("s", images=[(big, "wide")])])
    uri = re.search(r'src="data:image/png;base64,([^"]+)"', out.read_text()).group(1)
    shown = Image.open(io.BytesIO(base64.b64decode(uri)))
    assert shown.size == (MAX_IMAGE_PX, 150) and Image.open(big).size == (2400, 300)
