"""A self-contained HTML report of navigation runs: sections of paragraphs, key figures, tables and pictures, in one
file with every image embedded as a data URI, so that it can be mailed or opened anywhere without its folder.
Dependency-free (no template engine): all text goes through html.escape."""

from __future__ import annotations

import base64
import html
from dataclasses import dataclass, field
from pathlib import Path

from kiterunner.errors import ConfigError
from kiterunner.outputs import atomic_write_bytes

_MIME = {".png": "image/png", ".gif": "image/gif"}
MAX_IMAGE_PX = 1200  # the page is 1100 px wide
_CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", Roboto, "DejaVu Sans", sans-serif; line-height: 1.45;
       color: #222; max-width: 1100px; margin: 2em auto; padding: 0 1em; }
h1 { margin-bottom: 0.2em; } .subtitle { color: #666; margin-top: 0; }
h2 { border-bottom: 1px solid #ccc; padding-bottom: 0.2em; margin-top: 1.6em; }
table { border-collapse: collapse; margin: 0.8em 0; font-size: 0.92em; display: block; overflow-x: auto; max-width: 100%; }
th, td { border: 1px solid #999; padding: 0.25em 0.6em; text-align: left; }
th { background: #eee; }
dl { display: grid; grid-template-columns: max-content auto; gap: 0.2em 1.2em; }
dt { font-weight: bold; } dd { margin: 0; }
figure { margin: 1em 0; } img { max-width: 100%; height: auto; }
figcaption { color: #555; font-size: 0.9em; }
"""


@dataclass
class ReportSection:
    """One titled part of a report; tables are (header, rows), images (file, caption) of PNG or GIF files."""

    title: str
    paragraphs: list[str] = field(default_factory=list)
    tables: list[tuple[list[str], list[list[str]]]] = field(default_factory=list)
    images: list[tuple[Path, str]] = field(default_factory=list)
    metrics: dict[str, str] = field(default_factory=dict)


def _data_uri(path: Path) -> str:
    """The image file as a base64 data URI; a missing file or one that is not PNG/GIF is refused by name."""
    path = Path(path)
    mime = _MIME.get(path.suffix.lower())
    if mime is None:
        raise ConfigError(f"report image {path} must be a .png or .gif file")
    if not path.is_file():
        raise ConfigError(f"report image {path} does not exist")
    data = path.read_bytes()
    if mime == "image/png":
        data = _fit_png(data)
    return f"data:{mime};base64," + base64.b64encode(data).decode("ascii")


def _fit_png(data: bytes) -> bytes:
    """A PNG larger than the page needs (MAX_IMAGE_PX) is shrunk for the report, which keeps it a few MB; the file
    beside the report keeps its full resolution."""
    import io

    from PIL import Image

    img = Image.open(io.BytesIO(data))
    if max(img.size) <= MAX_IMAGE_PX:
        return data
    k = MAX_IMAGE_PX / max(img.size)
    small = img.convert("RGB").resize((max(1, round(img.width * k)), max(1, round(img.height * k))), Image.LANCZOS)
    buf = io.BytesIO()
    small.save(buf, format="PNG", optimize=True)
    return buf.getvalue()


def _table(header: list[str], rows: list[list[str]]) -> str:
    e = html.escape
    head = "".join(f"<th>{e(str(h))}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{e(str(c))}</td>" for c in row) + "</tr>" for row in rows)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def _section(s: ReportSection) -> str:
    e = html.escape
    parts = [f"<section><h2>{e(s.title)}</h2>"]
    parts += [f"<p>{e(p)}</p>" for p in s.paragraphs]
    if s.metrics:
        parts.append("<dl>" + "".join(f"<dt>{e(str(k))}</dt><dd>{e(str(v))}</dd>" for k, v in s.metrics.items())
                     + "</dl>")
    parts += [_table(h, r) for h, r in s.tables]
    for path, caption in s.images:
        parts.append(f'<figure><img src="{_data_uri(path)}" alt="{e(caption, quote=True)}">'
                     f"<figcaption>{e(caption)}</figcaption></figure>")
    parts.append("</section>")
    return "\n".join(parts)


def write_report(path: str | Path, title: str, sections: list[ReportSection], *, subtitle: str | None = None
                 ) -> Path:
    """Write one self-contained HTML file (images embedded, text escaped, inline CSS) and return its path."""
    e = html.escape
    body = "\n".join(_section(s) for s in sections)  # before writing anything: a missing image refuses the report
    sub = f'<p class="subtitle">{e(subtitle)}</p>' if subtitle else ""
    page = (f'<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
            f'<meta name="viewport" content="width=device-width, initial-scale=1">\n<title>{e(title)}</title>\n'
            f"<style>{_CSS}</style>\n</head>\n<body>\n<h1>{e(title)}</h1>{sub}\n{body}\n</body>\n</html>\n")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    return atomic_write_bytes(path, page.encode("utf-8"))


def markdown_table_to_rows(md: str) -> tuple[list[str], list[list[str]]]:
    """A pipe table as tables.py writes it ("| a | b |", a "| --- |" rule, then rows) -> (header, rows)."""
    lines = [ln.strip() for ln in md.strip().splitlines() if ln.strip()]
    if len(lines) < 2 or not all(ln.startswith("|") and ln.endswith("|") for ln in lines):
        raise ConfigError("not a Markdown pipe table: every line must start and end with '|', with a header and "
                          "a rule line")

    def cells(line: str) -> list[str]:
        return [c.strip() for c in line[1:-1].split("|")]

    header, rule = cells(lines[0]), cells(lines[1])
    if len(rule) != len(header) or not all(c and set(c) <= set("-:") for c in rule):
        raise ConfigError("not a Markdown pipe table: its second line must be a '| --- |' rule per column")
    rows = [cells(ln) for ln in lines[2:]]
    bad = [i for i, r in enumerate(rows) if len(r) != len(header)]
    if bad:
        raise ConfigError(f"Markdown table row {bad[0] + 1} has {len(rows[bad[0]])} cells, the header "
                          f"{len(header)}")
    return header, rows
